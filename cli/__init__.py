"""ctgplan.cli."""
