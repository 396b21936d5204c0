"""Running experiments: the loop, run directories, spawns, held-out scoring, tracking, validation."""
