"""ctgplan.terrain."""
