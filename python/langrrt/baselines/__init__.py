"""Independent Python implementations, for cross-checks and benchmark baselines."""
