"""Example plugins for spap: a planner and a prediction model from outside the spap package (docs/extending.md)."""
