"""Figures (matplotlib ``Figure()``) and the HTML page."""
