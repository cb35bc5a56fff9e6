"""What a run leaves: output folders, results and signals.csv, metrics, checks, figures."""
