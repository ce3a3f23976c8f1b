"""Plant parameters and pure dynamics of the 2-DOF helicopter."""
