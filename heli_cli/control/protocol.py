"""What the closed loop needs from a controller."""

from __future__ import annotations

from typing import Protocol

from heli_cli.control.adaptive import ControlTerms


class Controller(Protocol):
    """A state-feedback controller with optional adaptive states What (m x 2) and Dhat."""

    variant: str

    @property
    def nodes(self) -> int:
        """m, the number of rows of What (0 for a controller without a network)."""

    @property
    def uses_barrier(self) -> bool:
        """Whether |xi| reaching 1 ends the run (the barrier is part of the design)."""

    @property
    def compiled(self) -> bool:
        """Whether the compiled kernel implements this controller (else the numpy RK4 runs it)."""

    def evaluate(self, x1, x2, W, Dhat, reference, envelope) -> ControlTerms:
        """u0 [V], the error terms and the adaptation rates at one state (broadcasts over time)."""
