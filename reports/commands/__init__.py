"""The functions the commands run: fly, batch, ctg-map, report."""
