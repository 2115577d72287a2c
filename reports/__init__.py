"""ctgplan.reports."""
