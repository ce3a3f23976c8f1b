"""Gaussian radial basis function network, Lemma 2 / eq. (31).

The paper gives only the input Z = [x1, x2, x_d', x_d'', alpha] (10 values)
and 64 nodes. Project default (docs/paper-reading.md): Gaussian nodes
exp(-|Z - c|^2 / (2 b^2)), width b = 1.5, centres uniform in a box from a
recorded seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Half-widths of the default centre box for Z = [x1, x2, x_d', x_d'', alpha].
PAPER_BOX = {"x1": 1.5, "x2": 1.0, "xd_dot": 0.7, "xd_ddot": 0.35, "alpha": 1.0}


@dataclass(frozen=True)
class RBFNetwork:
    """m Gaussian nodes with centres ``centres`` (m x 10) and common width ``width``."""

    centres: np.ndarray
    width: float

    @property
    def nodes(self) -> int:
        return self.centres.shape[0]

    @classmethod
    def uniform_in_box(cls, nodes: int, width: float, box: dict[str, float], seed: int) -> "RBFNetwork":
        """Centres drawn uniformly in ``[-h, h]`` per input, ``h`` from ``box``, from ``seed``."""
        half = np.repeat([box["x1"], box["x2"], box["xd_dot"], box["xd_ddot"], box["alpha"]], 2)
        rng = np.random.default_rng(seed)
        return cls(rng.uniform(-half, half, size=(nodes, half.size)), float(width))

    def activations(self, Z: np.ndarray) -> np.ndarray:
        """Phi(Z) [-], shape ``Z.shape[:-1] + (m,)``."""
        sq = np.sum((Z[..., None, :] - self.centres) ** 2, axis=-1)
        return np.exp(-sq / (2.0 * self.width**2))


def network_input(x1, x2, xd_dot, xd_ddot, alpha) -> np.ndarray:
    """Z of eq. (31): [x1, x2, x_d', x_d'', alpha] stacked on the last axis."""
    return np.concatenate([x1, x2, xd_dot, xd_ddot, alpha], axis=-1)
