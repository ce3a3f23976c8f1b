"""heli: constrained adaptive control experiments on a 2-DOF helicopter.

Variable names in the physics modules follow the source paper (x1, x2, z1, z2,
xi, kbar, ...); see ``docs/paper-reading.md`` for how its typos are read.
"""

__version__ = "0.1.0"
