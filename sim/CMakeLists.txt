# sim component targets
