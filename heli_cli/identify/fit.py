"""Output error by windowed simulation: the plant (1)-(4) driven open loop by the recorded voltages.

The record is cut into windows of ``window_s``; each window's simulation starts
from the recorded state at its first sample (the filtered angles, and the
filtered derivative or the record's rates) and runs open loop under the
recorded voltages, held between samples (zero-order hold, as the target
applies them), with RK4. ``scipy.optimize.least_squares`` minimises the
simulated-minus-measured angles over every window, each axis divided by the
spread of its measured angle. Short windows keep the open-loop simulation near
the data although the record was taken in closed loop; the voltages are
measured, so the measurement noise does not bias the result as it biases the
equation-error start (``regressors``).

Standard errors come from the Jacobian at the solution, s^2 (J^T J)^-1 with
s^2 the residual variance; they take the residuals as independent, which
samples of one window are not, so they are a lower bound. A parameter whose
standard error exceeds ``UNIDENTIFIABLE`` of its value is reported as not
identifiable from the record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from heli_cli.identify.record import Record
from heli_cli.identify.regressors import equation_error, smooth
from heli_cli.model.plant import PlantParams, acceleration

#: Default window of the windowed simulation [s].
WINDOW_S = 0.5
#: The longest RK4 step [s]; a longer sample time is split into equal steps.
MAX_STEP = 0.005
#: A parameter whose standard error is more than this fraction of its value is not identifiable from the record.
UNIDENTIFIABLE = 0.5
#: Most evaluations of the residuals (each a simulation of every window) in the output-error fit.
MAX_EVALUATIONS = 200
#: Fixed by default, and why: the scale of (1)-(2) is not in voltages and angles.
DEFAULT_FIXED = {
    "M_o": "mass: with l_o and g_o it sets m g l, the scale of the pitch equation",
    "l_o": "centre-of-mass distance: with M_o and g_o it sets m g l",
    "g_o": "gravitational acceleration",
    "J_oyy": "yaw inertia: the yaw equation has no other known torque (m l^2 terms aside), so it sets the yaw scale",
}
#: Lower bounds of the parameters (the rest are unbounded).
LOWER = {"J_opp": 1e-12, "J_oyy": 1e-12, "M_o": 1e-12, "D_opp": 0.0, "D_oyy": 0.0, "l_o": 0.0, "g_o": 0.0}
AXES = ("pitch", "yaw")


def combinations(p) -> dict[str, float]:
    """What a record of voltages and angles determines whatever is fixed: each axis's torques per unit inertia at
    theta = 0 (pitch: m g l, D_p, K_pp, K_py over J_p + m l^2 [1/s^2, 1/s, rad/s^2/V]; yaw: D_y, K_yp, K_yy over
    J_y + m l^2)."""
    j_p, j_y = p.J_opp + p.M_o * p.l_o**2, p.J_oyy + p.M_o * p.l_o**2
    return {"mgl/J_pitch": p.M_o * p.g_o * p.l_o / j_p, "D_opp/J_pitch": p.D_opp / j_p,
            "K_opp/J_pitch": p.K_opp / j_p, "K_opy/J_pitch": p.K_opy / j_p,
            "D_oyy/J_yaw": p.D_oyy / j_y, "K_oyp/J_yaw": p.K_oyp / j_y, "K_oyy/J_yaw": p.K_oyy / j_y}


@dataclass(frozen=True)
class Windows:
    """A record cut into ``count`` windows of ``length`` samples (consecutive windows share an end sample)."""

    x0: np.ndarray  #: (count, 4) the filtered state at each window's start: angles [rad], rates [rad/s]
    voltages: np.ndarray  #: (count, length - 1, 2) voltages held over each step [V]
    measured: np.ndarray  #: (count, length, 2) measured angles [rad], the window's first sample included
    t: np.ndarray  #: (count, length) their times [s]
    dt: float

    @classmethod
    def of(cls, record: Record, window_s: float) -> "Windows":
        length = max(2, int(round(window_s / record.dt)) + 1)
        count = (len(record) - 1) // (length - 1)
        if count < 1:
            raise ValueError(f"the record ({len(record)} samples) is shorter than one window ({length} samples)")
        s = smooth(record)
        starts = np.arange(count) * (length - 1)
        samples = starts[:, None] + np.arange(length)[None, :]
        x0 = np.column_stack([s.angles[starts], s.rates[starts]])
        return cls(x0, record.voltages[samples[:, :-1]], record.angles[samples], record.t[samples], record.dt)



def rk4_held_step(plant: PlantParams, x1: np.ndarray, x2: np.ndarray, u: np.ndarray, h: float):
    """One RK4 step of h seconds of the plant (1)-(7) with angles ``x1``, rates ``x2`` and the voltages ``u``
    held, no disturbance: the (angles, rates) after it."""
    zero = np.zeros_like(x1)
    a1 = acceleration(plant, x1, x2, u, zero)
    a2 = acceleration(plant, x1 + 0.5 * h * x2, x2 + 0.5 * h * a1, u, zero)
    a3 = acceleration(plant, x1 + 0.5 * h * (x2 + 0.5 * h * a1), x2 + 0.5 * h * a2, u, zero)
    a4 = acceleration(plant, x1 + h * (x2 + 0.5 * h * a2), x2 + h * a3, u, zero)
    return x1 + h * x2 + h * h / 6.0 * (a1 + a2 + a3), x2 + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)

def simulate(p: PlantParams, w: Windows, x0: np.ndarray | None = None) -> np.ndarray:
    """Angles (..., count, length, 2) [rad] of every window, open loop from ``x0`` (..., count, 4) under its voltages.

    ``p``'s fields may be arrays of shape (S, 1) and ``x0`` of shape (S, count, 4): S sets at once (a
    finite-difference Jacobian). ``x0`` defaults to the windows' filtered initial states."""
    substeps = max(1, math.ceil(w.dt / MAX_STEP - 1e-9))
    h = w.dt / substeps
    x0 = w.x0 if x0 is None else x0
    lead = np.broadcast(*(np.asarray(getattr(p, n)) for n in PlantParams.names())).shape[:-1]
    lead = np.broadcast_shapes(lead, x0.shape[:-2])
    x1 = np.broadcast_to(x0[..., :2], (*lead, *x0.shape[-2:-1], 2)).copy()
    x2 = np.broadcast_to(x0[..., 2:], x1.shape).copy()
    out = np.empty((*x1.shape[:-1], w.voltages.shape[1] + 1, 2))
    out[..., 0, :] = x1
    for k in range(w.voltages.shape[1]):
        u = np.broadcast_to(w.voltages[:, k], x1.shape)
        for _ in range(substeps):
            x1, x2 = rk4_held_step(p, x1, x2, u, h)
        out[..., k + 1, :] = x1
    return out


def fit_percent(measured: np.ndarray, simulated: np.ndarray) -> dict[str, float]:
    """Per axis 100 (1 - ||y - yhat|| / ||y - mean y||) [%] over the given samples (the last axis is the angle)."""
    y, yhat = measured.reshape(-1, 2), simulated.reshape(-1, 2)
    ok = np.all(np.isfinite(yhat), axis=1)
    result = {}
    for i, axis in enumerate(AXES):
        spread = np.linalg.norm(y[:, i] - y[:, i].mean())
        error = np.linalg.norm(y[:, i] - yhat[:, i]) if ok.all() else math.inf
        result[axis] = 100.0 * (1.0 - error / spread) if spread > 0 else -math.inf
    return result


@dataclass
class Identification:
    """What ``identify`` found: the plant, its free and fixed parameters, their uncertainty and the fit."""

    plant: PlantParams
    start: PlantParams
    fixed: dict[str, float]
    free: tuple[str, ...]
    standard_errors: dict[str, float]
    combination_errors: dict[str, float]
    fit: dict[str, float]
    start_fit: dict[str, float]
    windows: Windows
    simulated: np.ndarray
    evaluations: int
    message: str
    validation: dict = field(default_factory=dict)

    @property
    def not_identifiable(self) -> list[str]:
        return [n for n in self.free if not (self.standard_errors[n] <= UNIDENTIFIABLE * abs(getattr(self.plant, n)))]


def _params(base: PlantParams, free: tuple[str, ...], x: np.ndarray) -> PlantParams:
    """``base`` with the free parameters set from ``x``: a vector, or (S, n) for S sets (fields become (S, 1))."""
    if x.ndim == 1:
        return base.with_overrides(**{n: float(v) for n, v in zip(free, x)})
    values = {n: np.full((x.shape[0], 1), getattr(base, n)) for n in PlantParams.names()}
    values.update({n: x[:, [i]] for i, n in enumerate(free)})
    return PlantParams(**values)


def _covariance(jp: np.ndarray, js: np.ndarray, s2: float) -> np.ndarray:
    """The parameters' covariance s^2 (J^T J)^-1, its parameter block, with every window's initial state estimated too.

    ``jp`` (count, rows, p): residuals per parameter; ``js`` (count, rows, 4): per window state. The states'
    block of J^T J is block diagonal, so the parameters' block of the inverse is the inverse of the Schur
    complement A - sum_w B_w D_w^-1 B_w^T."""
    a = np.einsum("wrp,wrq->pq", jp, jp)
    b = np.einsum("wrp,wrj->wpj", jp, js)
    d = np.einsum("wri,wrj->wij", js, js)
    schur = a - np.einsum("wpi,wij,wqj->pq", b, np.linalg.pinv(d), b)
    return s2 * np.linalg.pinv(schur)


def output_error(record: Record, fixed: dict[str, float], start: PlantParams | None = None,
                 window_s: float = WINDOW_S, progress=None) -> Identification:
    """The plant of (1)-(7) that best predicts ``record``'s angles from its voltages, ``fixed`` held.

    Multiple shooting: every window's initial state (angles and rates) is estimated with the parameters,
    from the filtered record as the start. ``start``: the values the free parameters start from before the
    equation-error step (Table 1 by default) and that the regression holds the mass, distance and g at if
    they are free. ``progress()`` is called after every evaluation.
    """
    base = (start or PlantParams()).with_overrides(**fixed)
    free = tuple(n for n in PlantParams.names() if n not in fixed)
    windows = Windows.of(record, window_s)
    first = equation_error(record, base, free)
    with np.errstate(all="ignore"):
        start_fit = fit_percent(windows.measured[:, 1:], simulate(first, windows)[:, 1:])
    shot = _multiple_shooting(first, free, windows, progress)
    fit = fit_percent(windows.measured[:, 1:], shot.simulated[:, 1:])
    return Identification(shot.plant, first, dict(fixed), free, shot.errors,
                          _combination_errors(shot.plant, free, shot.covariance), fit, start_fit, windows,
                          shot.simulated, shot.evaluations, shot.message)


@dataclass(frozen=True)
class _Shot:
    plant: PlantParams
    simulated: np.ndarray
    covariance: np.ndarray
    errors: dict[str, float]
    evaluations: int
    message: str


def _multiple_shooting(first: PlantParams, free: tuple[str, ...], windows: Windows, progress=None) -> _Shot:
    """Least squares over the free parameters (from ``first``) and every window's initial state (from the record)."""
    from scipy.optimize import least_squares
    from scipy.sparse import csr_matrix

    count, length = windows.measured.shape[:2]
    p = len(free)
    scale = np.array([windows.measured[..., i].std() or 1.0 for i in range(2)])
    typical = np.array([max(abs(getattr(first, n)), 1e-6) for n in free])
    state_scale = np.maximum(np.concatenate([scale, windows.x0[:, 2:].std(axis=0)]), 1e-3)
    lower = np.array([LOWER.get(n, -np.inf) for n in free])
    x0 = np.maximum([getattr(first, n) for n in free], np.where(np.isfinite(lower), lower + 1e-6 * typical, -np.inf))
    z0 = np.concatenate([x0, windows.x0.ravel()])
    rows = np.arange(count * length * 2).reshape(count, length * 2)
    state_rows = np.repeat(rows, 4, axis=0).ravel()
    state_cols = (p + np.arange(count * 4)).repeat(length * 2)
    evaluations = 0
    blocks = {}

    def residuals_of(simulated):
        r = (simulated - windows.measured) / scale
        return np.where(np.isfinite(r), r, 1e6)

    def split(z):
        return z[:p], z[p:].reshape(count, 4)

    def fun(z):
        nonlocal evaluations
        evaluations += 1
        if progress:
            progress()
        x, states = split(z)
        return residuals_of(simulate(_params(first, free, x), windows, states)).ravel()

    def jac(z):
        x, states = split(z)
        h, hs = 1e-6 * typical, 1e-6 * state_scale
        params = _params(first, free, np.vstack([x, x + np.diag(h), np.repeat(x[None], 4, axis=0)]).reshape(1 + p + 4, p))
        x0s = np.repeat(states[None], 1 + p + 4, axis=0)
        x0s[1 + p:] += (np.eye(4) * hs)[:, None, :]
        r = residuals_of(simulate(params, windows, x0s)).reshape(1 + p + 4, count, length * 2)
        jp = np.moveaxis((r[1:1 + p] - r[0]) / h[:, None, None], 0, -1)  # (count, rows, p)
        js = np.moveaxis((r[1 + p:] - r[0]) / hs[:, None, None], 0, -1)  # (count, rows, 4)
        blocks["jp"], blocks["js"] = jp, js
        data = np.concatenate([jp.reshape(count * length * 2, p).ravel(), np.moveaxis(js, -1, 1).ravel()])
        row_index = np.concatenate([np.repeat(rows.ravel(), p), state_rows])
        col_index = np.concatenate([np.tile(np.arange(p), count * length * 2), state_cols])
        return csr_matrix((data, (row_index, col_index)), shape=(count * length * 2, p + count * 4))

    with np.errstate(all="ignore"):
        bounds = (np.concatenate([lower, np.full(count * 4, -np.inf)]), np.full(p + count * 4, np.inf))
        result = least_squares(fun, z0, jac=jac, bounds=bounds, method="trf", tr_solver="lsmr",
                               x_scale=np.concatenate([typical, np.tile(state_scale, count)]), max_nfev=MAX_EVALUATIONS)
        x, states = split(result.x)
        plant = _params(first, free, x)
        jac(result.x)
        s2 = float(result.fun @ result.fun) / max(result.fun.size - p - count * 4, 1)
        covariance = _covariance(blocks["jp"], blocks["js"], s2) if p else np.zeros((0, 0))
        simulated = simulate(plant, windows, states)
    errors = {n: float(math.sqrt(max(covariance[i, i], 0.0))) for i, n in enumerate(free)}
    return _Shot(plant, simulated, covariance, errors, evaluations, result.message)


def _combination_errors(plant: PlantParams, free: tuple[str, ...], covariance: np.ndarray) -> dict[str, float]:
    """Standard errors of ``combinations`` by first-order propagation of the parameters' covariance."""
    names = list(combinations(plant))
    if not free:
        return {n: 0.0 for n in names}
    x = np.array([getattr(plant, n) for n in free])
    c0 = np.array(list(combinations(plant).values()))
    gradient = np.empty((len(names), len(free)))
    for i in range(len(free)):
        h = 1e-7 * max(abs(x[i]), 1e-9)
        xi = x.copy()
        xi[i] += h
        gradient[:, i] = (np.array(list(combinations(_params(plant, free, xi)).values())) - c0) / h
    variance = np.einsum("ij,jk,ik->i", gradient, covariance, gradient)
    return {n: float(math.sqrt(max(v, 0.0))) for n, v in zip(names, variance)}


def predict(plant: PlantParams, record: Record, window_s: float = WINDOW_S) -> tuple[Windows, np.ndarray, dict]:
    """``record``'s windows, their simulation with ``plant`` and the fit per axis [%] (a validation record).

    The plant is held; only each window's initial state is estimated, as for the identification record."""
    windows = Windows.of(record, window_s)
    shot = _multiple_shooting(plant, (), windows)
    return windows, shot.simulated, fit_percent(windows.measured[:, 1:], shot.simulated[:, 1:])
