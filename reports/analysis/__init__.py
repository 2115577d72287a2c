"""What a log says: the summary, the limit accounting, a run's world rebuilt from its log, the -v lines."""
