"""Run a Monte Carlo study: n sampled plants (and disturbances) on the compiled batch, or on the digital loop.

A study of a digital controller (``controller.sample_time > 0``: the rig) runs
its scenarios one after another on the digital loop (``heli_cli/sim/digital.py``,
numpy only, which holds the GIL: threads would not run it faster); each scenario
has the same sensors and sensor noise seed, only its plant (and disturbance) differ.

Scenarios stream in chunks (CHUNK_SCENARIOS): built, simulated, reduced to one
metrics row each and written (``run_to_file``: chunk by chunk into
mc_metrics.parquet), so memory does not grow with n beyond a few bytes per
scenario (MEMORY_PER_SCENARIO). The summary stays exact: it reads one metric
column (all n values) at a time.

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

from heli_cli.metrics.core import compute_metrics
from heli_cli.metrics.labels import HEADLINE
from heli_cli.montecarlo import sampling, stats
from heli_cli.sim.trajectory import Trajectory

#: Signals summarised as percentile bands over the scenarios, and the percentiles [%].
BAND_SIGNALS = ("x1", "z1", "u")
BAND_PERCENTILES = (5.0, 50.0, 95.0)
#: At most this many band samples in time (the output grid is subsampled evenly).
BAND_POINTS = 2000
#: Metrics that may pick the worst scenario (largest over both axes is worst).
#: Scenarios built, simulated and reduced at once: bounds the rows (and loop objects) held.
CHUNK_SCENARIOS = 4096
#: Percentile bands are taken over the first this many scenarios (an i.i.d. sample of the study;
#: all of them for n <= BAND_SCENARIOS); their samples cost up to 48 kB per scenario.
BAND_SCENARIOS = 1000
#: Bytes held per scenario by ``run_to_file`` at its peak: the summary holds one metric column
#: and its finite values (8 B each; median and percentile partition those in place), the worst
#: scenario two columns; plus the status code and envelope flag (1 B each). Measured slope:
#: ``python benchmarks/mc_memory.py --summary 4000000``.
MEMORY_PER_SCENARIO = 32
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

    def varied(self) -> str:
        """What differs between the scenarios, in words; empty when nothing does."""
        parts = []
        if self.plant_spread > 0 and self.parameters:
            parts.append(f"plant {', '.join(self.parameters)} within +-{100 * self.plant_spread:g} %")
        if self.disturbance_amplitude_spread > 0:
            parts.append(f"disturbance amplitude within +-{100 * self.disturbance_amplitude_spread:g} %")
        if self.disturbance_phase:
            parts.append("disturbance phase uniform in [0, 2 pi)")
        return "; ".join(parts)


@dataclass
class MonteCarloResult:
    rows: object  #: pandas DataFrame, one row per scenario (None from ``run_to_file``: the rows are in the file)
    summary: dict  #: its ``worst`` names the worst scenario (``scenario``: its index)
    worst_trajectory: Trajectory
    bands: dict  #: {"t": (k,), name: {"p5": (k, 2), "p50": ..., "p95": ...}}


def scenarios(experiment, settings: StudySettings, start: int = 0, stop: int | None = None):
    """(members for the batch, draws) of scenarios ``start:stop`` (default all), each with the experiment's initial state."""
    loop = experiment.loop
    stop = settings.n if stop is None else stop
    d = sampling.draw_rows(settings.n, settings.seed, start, stop, settings.parameters, settings.plant_spread,
                           settings.disturbance_amplitude_spread, settings.disturbance_phase)
    randomise = settings.disturbance_amplitude_spread > 0 or settings.disturbance_phase
    members = []
    for i in range(stop - start):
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


@dataclass
class _Outcomes:
    """What the summary needs besides the metric columns: 2 bytes per scenario."""

    codes: np.ndarray  #: (n,) int8, index into ``names``
    names: list  #: statuses in order of first appearance
    left: np.ndarray  #: (n,) bool, left the envelope


def _summary(column, n: int, outcomes: _Outcomes) -> dict:
    """Headline statistics per axis and the probability of leaving the envelope.

    ``column(name)`` returns a metric column over all n scenarios (one at a time:
    quantiles need every value). Statuses are counted most frequent first, ties in
    order of first appearance (as pandas' ``value_counts``).
    """
    counts = np.bincount(outcomes.codes, minlength=len(outcomes.names))
    order = sorted(range(len(outcomes.names)), key=lambda k: -counts[k])
    out: dict = {"n": int(n), "status_counts": {outcomes.names[k]: int(counts[k]) for k in order}}
    for name in HEADLINE:
        for axis in (1, 2):
            out[f"{name}_{axis}"] = stats.describe(column(f"{name}_{axis}"))
    k = int(outcomes.left.sum())
    lo, hi = stats.clopper_pearson(k, n)
    out["left_envelope"] = {"count": k, "probability": k / n, "ci95_low": lo, "ci95_high": hi}
    return out


def _chunk_table(members, draws, records, start: int, settings: StudySettings):
    """The rows of scenarios ``start:start + len(records)``: sampled parameters, factors, metrics, left_envelope."""
    import pandas as pd

    table = {"scenario": np.arange(start, start + len(records))}
    for j, name in enumerate(draws.parameters):
        table[f"plant.{name}"] = [getattr(m[0].plant, name) for m in members]
        table[f"factor.{name}"] = draws.plant_factors[:, j]
    if settings.disturbance_amplitude_spread > 0 or settings.disturbance_phase:
        table["factor.disturbance_amplitude_1"] = draws.amplitude_factors[:, 0]
        table["factor.disturbance_amplitude_2"] = draws.amplitude_factors[:, 1]
    if draws.phases is not None:
        table["disturbance_phase_1"], table["disturbance_phase_2"] = draws.phases[:, 0], draws.phases[:, 1]
    rows = pd.concat([pd.DataFrame(table), pd.DataFrame.from_records(records)], axis=1)
    rows["left_envelope"] = [left_envelope(m) for m in records]
    return rows


def _stream(experiment, settings: StudySettings, write, progress, chunk_size: int):
    """Build, simulate and reduce the scenarios ``chunk_size`` at a time; ``write(rows)`` per chunk.

    Held across chunks: 2 bytes per scenario (``_Outcomes``) and the band samples
    of the first BAND_SCENARIOS scenarios. Returns (outcomes, bands, solver).
    """
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    solver = replace(experiment.solver, method="rk4", backend="numba")
    grid = solver.grid()
    stride = max(1, -(-grid.size // BAND_POINTS))
    band_t = grid[::stride]
    n_band = min(settings.n, BAND_SCENARIOS)
    bands_raw = {name: np.full((n_band, band_t.size, 2), np.nan, dtype=np.float32) for name in BAND_SIGNALS}
    codes, names, left = np.empty(settings.n, dtype=np.int8), {}, np.empty(settings.n, dtype=bool)
    done = 0
    for start in range(0, settings.n, chunk_size):
        stop = min(settings.n, start + chunk_size)

        def reduce(i, traj, start=start):
            m = compute_metrics(traj, experiment.settle_window, experiment.settle_tol)
            if start + i >= n_band:
                return m, None
            keep = min(band_t.size, -(-traj.t.size // stride))
            return m, {name: traj[name][::stride][:keep] for name in BAND_SIGNALS}

        members, draws = scenarios(experiment, settings, start, stop)
        records: list = [None] * (stop - start)
        for i, (metrics, band) in _simulate_members(members, solver, settings.threads, reduce):
            records[i] = metrics
            for name, arr in (band or {}).items():
                bands_raw[name][start + i, :arr.shape[0]] = arr
            done += 1
            if progress is not None:
                progress(done)
        for i, m in enumerate(records):
            codes[start + i] = names.setdefault(m["status"], len(names))
            left[start + i] = left_envelope(m)
        write(_chunk_table(members, draws, records, start, settings))
    bands = {"t": band_t}
    with np.errstate(all="ignore"), _quiet_all_nan():
        for name, arr in bands_raw.items():
            bands[name] = {f"p{p:g}": np.nanpercentile(arr, p, axis=0) for p in BAND_PERCENTILES}
    return _Outcomes(codes, list(names), left), bands, solver


def _simulate_members(members, solver, threads, reduce):
    """(index, reduce(index, trajectory)) of every member: the compiled batch, or the digital loop one by one."""
    if members and members[0][0].digital is not None:
        for i, (loop, s0) in enumerate(members):
            yield i, reduce(i, _simulate_one(loop, s0, solver))
        return
    from heli_cli.sim.batch import iter_batch

    yield from iter_batch(members, solver, threads, reduce)


def _simulate_one(loop, s0, solver) -> Trajectory:
    """One scenario as the study simulates it: the digital loop, or the compiled kernel."""
    if loop.digital is not None:
        from heli_cli.sim.digital import simulate_digital

        return simulate_digital(loop, s0, solver)
    from heli_cli.sim.compiled import simulate_compiled

    return simulate_compiled(loop, s0, solver)


def _finish(experiment, settings: StudySettings, column, outcomes: _Outcomes, bands, solver, rows) -> MonteCarloResult:
    """Summary, worst scenario (simulated again: deterministic) and the result."""
    summary = _summary(column, settings.n, outcomes)
    worst = _worst(column, outcomes, settings.worst_by)
    summary["varied"] = settings.varied()
    summary["worst"] = {"scenario": worst, "by": settings.worst_by, "status": outcomes.names[outcomes.codes[worst]]}
    (loop, s0), = scenarios(experiment, settings, worst, worst + 1)[0]
    return MonteCarloResult(rows, summary, _simulate_one(loop, s0, solver), bands)


def run(experiment, settings: StudySettings, progress=None, chunk_size: int = CHUNK_SCENARIOS) -> MonteCarloResult:
    """Simulate every scenario (compiled batch, or the digital loop) and summarise, keeping the rows table in memory.

    ``progress(done)`` after each scenario. For large studies use ``run_to_file``.
    """
    import pandas as pd

    frames: list = []
    outcomes, bands, solver = _stream(experiment, settings, frames.append, progress, chunk_size)
    rows = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    return _finish(experiment, settings, lambda c: rows[c].to_numpy(), outcomes, bands, solver, rows)


def run_to_file(experiment, settings: StudySettings, path, progress=None,
                chunk_size: int = CHUNK_SCENARIOS) -> MonteCarloResult:
    """``run``, streaming the rows into the Parquet file ``path`` (atomically) instead of memory; ``rows`` is None.

    Memory stays flat in n apart from MEMORY_PER_SCENARIO bytes per scenario: the
    summary reads one metric column of the file at a time.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from heli_cli.sinks.files import atomic_path

    with atomic_path(path) as tmp:
        writer = None
        try:
            def write(rows):
                nonlocal writer
                table = pa.Table.from_pandas(rows, schema=None if writer is None else writer.schema, preserve_index=False)
                if writer is None:
                    writer = pq.ParquetWriter(tmp, table.schema)
                writer.write_table(table)

            outcomes, bands, solver = _stream(experiment, settings, write, progress, chunk_size)
        finally:
            if writer is not None:
                writer.close()

    return _finish(experiment, settings, lambda name: parquet_column(path, name), outcomes, bands, solver, None)


def parquet_column(path, name: str) -> np.ndarray:
    """One float column of a Parquet file, read row group by row group into one array (n floats, not twice that)."""
    import pyarrow.parquet as pq

    table = pq.ParquetFile(path)
    out, at = np.empty(table.metadata.num_rows), 0
    for group in range(table.num_row_groups):
        part = table.read_row_group(group, columns=[name]).column(0).to_numpy()
        out[at:at + part.size] = part
        at += part.size
    return out


def _worst(column, outcomes: _Outcomes, metric: str) -> int:
    """Index of the worst scenario: a diverged one first, then a barrier crossing, else the largest metric over both axes."""
    for status in ("diverged", "barrier_crossed"):
        if status in outcomes.names:
            return int(np.argmax(outcomes.codes == outcomes.names.index(status)))
    worst = np.array(column(f"{metric}_1"), dtype=float)  # a copy, changed in place below
    np.fmax(worst, np.asarray(column(f"{metric}_2"), dtype=float), out=worst)
    worst[np.isnan(worst)] = -np.inf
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
