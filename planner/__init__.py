"""ctgplan.planner."""
