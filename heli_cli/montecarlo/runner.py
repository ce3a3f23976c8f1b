"""Run a Monte Carlo study: n sampled plants (and disturbances) on the compiled batch.

Returns one metrics row per scenario, a summary (median, 95th percentile and
worst case of the headline metrics; probability of leaving the envelope with a
95 % Clopper-Pearson interval), the worst scenario's Trajectory (simulated
again, deterministic) and percentile bands of a few signals, for plots and the
Rerun recording (``views``).

A scenario "leaves the envelope" when x1 is on or outside a bound at a recorded
sample (``violations`` > 0 on either axis), when it ends ``barrier_crossed``,
or when it diverges (control is lost; counted as a failure).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from heli_cli.metrics.core import HEADLINE, compute_metrics
from heli_cli.montecarlo import sampling, stats
from heli_cli.sim.trajectory import Trajectory

#: Signals summarised as percentile bands over the scenarios, and the percentiles [%].
BAND_SIGNALS = ("x1", "z1", "u")
BAND_PERCENTILES = (5.0, 50.0, 95.0)
#: At most this many band samples in time (the output grid is subsampled evenly).
BAND_POINTS = 2000
#: Metrics that may pick the worst scenario (largest over both axes is worst).
WORST_METRICS = ("max_abs_xi", "max_abs_z1", "rmse_z1", "time_outside", "max_abs_u0", "saturated_fraction")


@dataclass(frozen=True)
class StudySettings:
    """The ``mc`` config node, checked (see config.schema.MCConfig)."""

    n: int
    seed: int = 0
    plant_spread: float = 0.0
    parameters: tuple[str, ...] = sampling.DEFAULT_PARAMETERS
    disturbance_amplitude_spread: float = 0.0
    disturbance_phase: bool = False
    threads: int | None = None
    worst_by: str = "rmse_z1"


@dataclass
class MonteCarloResult:
    rows: object  #: pandas DataFrame, one row per scenario
    summary: dict
    worst_index: int
    worst_trajectory: Trajectory
    bands: dict  #: {"t": (k,), name: {"p5": (k, 2), "p50": ..., "p95": ...}}


def scenarios(experiment, settings: StudySettings):
    """(members for the batch, draws): every sampled closed loop with the experiment's initial state."""
    loop = experiment.loop
    d = sampling.draw(settings.n, settings.seed, settings.parameters, settings.plant_spread,
                      settings.disturbance_amplitude_spread, settings.disturbance_phase)
    randomise = settings.disturbance_amplitude_spread > 0 or settings.disturbance_phase
    members = []
    for i in range(settings.n):
        plant = sampling.perturbed_plant(loop.plant, d.parameters, d.plant_factors[i])
        dist = loop.disturbance
        if randomise:
            dist = sampling.perturbed_disturbance(dist, d.amplitude_factors[i], None if d.phases is None else d.phases[i])
        # the controller (and its nominal model) and the reference/envelope objects are shared
        members.append((replace(loop, plant=plant, disturbance=dist), experiment.initial_state))
    return members, d


def left_envelope(metrics: dict) -> bool:
    return (metrics["violations_1"] + metrics["violations_2"] > 0
            or metrics["status"] in ("barrier_crossed", "diverged"))


def summarise(rows, n: int) -> dict:
    """Headline statistics per axis and the probability of leaving the envelope."""
    out: dict = {"n": int(n), "status_counts": {str(k): int(v) for k, v in rows["status"].value_counts().items()}}
    for name in HEADLINE:
        for axis in (1, 2):
            out[f"{name}_{axis}"] = stats.describe(rows[f"{name}_{axis}"].to_numpy())
    k = int(rows["left_envelope"].sum())
    lo, hi = stats.clopper_pearson(k, n)
    out["left_envelope"] = {"count": k, "probability": k / n, "ci95_low": lo, "ci95_high": hi}
    return out


def run(experiment, settings: StudySettings, progress=None) -> MonteCarloResult:
    """Simulate every scenario (compiled batch) and summarise; ``progress(done)`` after each."""
    import pandas as pd

    from heli_cli.sim.batch import iter_batch
    from heli_cli.sim.compiled import simulate_compiled

    solver = replace(experiment.solver, method="rk4", backend="numba")
    members, draws = scenarios(experiment, settings)
    grid = solver.grid()
    stride = max(1, -(-grid.size // BAND_POINTS))
    band_t = grid[::stride]
    bands_raw = {name: np.full((settings.n, band_t.size, 2), np.nan, dtype=np.float32) for name in BAND_SIGNALS}

    def reduce(i, traj):
        m = compute_metrics(traj, experiment.settle_window, experiment.settle_tol)
        keep = min(band_t.size, -(-traj.t.size // stride))
        return m, {name: traj[name][::stride][:keep] for name in BAND_SIGNALS}

    records: list = [None] * settings.n
    for done, (i, (metrics, band)) in enumerate(iter_batch(members, solver, settings.threads, reduce), start=1):
        records[i] = metrics
        for name, arr in band.items():
            bands_raw[name][i, :arr.shape[0]] = arr
        if progress is not None:
            progress(done)
    table = {"scenario": np.arange(settings.n)}
    for j, name in enumerate(draws.parameters):
        table[f"plant.{name}"] = [getattr(members[i][0].plant, name) for i in range(settings.n)]
        table[f"factor.{name}"] = draws.plant_factors[:, j]
    if settings.disturbance_amplitude_spread > 0 or settings.disturbance_phase:
        table["factor.disturbance_amplitude_1"] = draws.amplitude_factors[:, 0]
        table["factor.disturbance_amplitude_2"] = draws.amplitude_factors[:, 1]
    if draws.phases is not None:
        table["disturbance_phase_1"], table["disturbance_phase_2"] = draws.phases[:, 0], draws.phases[:, 1]
    rows = pd.concat([pd.DataFrame(table), pd.DataFrame.from_records(records)], axis=1)
    rows["left_envelope"] = [left_envelope(m) for m in records]
    summary = summarise(rows, settings.n)
    worst = worst_scenario(rows, settings.worst_by)
    summary["worst"] = {"scenario": worst, "by": settings.worst_by, "status": str(rows["status"].iloc[worst])}
    loop, s0 = members[worst]
    worst_traj = simulate_compiled(loop, s0, solver)
    bands = {"t": band_t}
    with np.errstate(all="ignore"), _quiet_all_nan():
        for name, arr in bands_raw.items():
            bands[name] = {f"p{p:g}": np.nanpercentile(arr, p, axis=0) for p in BAND_PERCENTILES}
    return MonteCarloResult(rows, summary, worst, worst_traj, bands)


def worst_scenario(rows, metric: str = "rmse_z1") -> int:
    """Index of the worst scenario: a diverged one first, then a barrier crossing, else the largest metric over both axes."""
    for status in ("diverged", "barrier_crossed"):
        hit = np.nonzero(rows["status"].to_numpy() == status)[0]
        if hit.size:
            return int(hit[0])
    worst = np.fmax(rows[f"{metric}_1"].to_numpy(dtype=float), rows[f"{metric}_2"].to_numpy(dtype=float))
    worst = np.where(np.isnan(worst), -np.inf, worst)
    return int(np.argmax(worst))


def views(result: MonteCarloResult) -> tuple[Trajectory, dict]:
    """(worst-case Trajectory, percentile bands) for a recording or a figure.

    Bands: ``{"t": (k,) [s], "x1" | "z1" | "u": {"p5", "p50", "p95": (k, 2) arrays}}``.
    """
    return result.worst_trajectory, result.bands


class _quiet_all_nan:
    """nanpercentile warns on columns that are NaN in every scenario (all stopped earlier)."""

    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        return self._w.__exit__(*exc)
