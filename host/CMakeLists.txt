# host component targets
