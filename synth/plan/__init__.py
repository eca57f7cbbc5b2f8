"""The patrol planner (paper V, Problem 2), target policies and the simulation loop."""
