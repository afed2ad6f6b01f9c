# dbc component targets
