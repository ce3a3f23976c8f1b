"""Closed-loop right-hand side, integrators and the Trajectory record."""
