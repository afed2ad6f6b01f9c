# bus component targets
