"""Pure functions from a Trajectory to numbers."""
