"""The graph planner: a graph convolutional network that plans on the workspace graph (paper Sec. IV)."""
