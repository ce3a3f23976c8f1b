"""What each metric is called and measured in, for every table that shows one.

A metric of ``heli_cli.metrics.core.compute_metrics`` in ``LABELS`` is per axis:
the name here (``rmse_z1``) gets ``_1`` (pitch) or ``_2`` (yaw) in a run's metrics.
``RUN_LABELS`` names the values a run has once (the adaptation states, the end
time, the wall time). ``header``
is the full column text (the run summary, the Monte Carlo table), ``short_header``
the narrow one of ``heli runs``; the unit is the one the metric's docstring in
``metrics/core.py`` gives (``-`` for a dimensionless number, left out of the short text).

No imports: the listing commands read it without numpy.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MetricLabel:
    text: str  #: what is measured, e.g. ``RMSE z1``
    unit: str  #: ``rad``, ``s``, ``V`` or ``-`` (dimensionless)
    fmt: str = "{:.4g}"  #: a value in a full table
    short: str | None = None  #: the text in a narrow table (default: ``text``)
    short_fmt: str | None = None  #: a value in a narrow table (default: ``fmt``)

    @property
    def header(self) -> str:
        """``RMSE z1 [rad]``."""
        return f"{self.text} [{self.unit}]"

    @property
    def short_header(self) -> str:
        """``rmse z1 [rad]``; a dimensionless metric without ``[-]``."""
        text = self.short or self.text
        return text if self.unit == "-" else f"{text} [{self.unit}]"

    @property
    def narrow_fmt(self) -> str:
        return self.short_fmt or self.fmt


LABELS: dict[str, MetricLabel] = {
    "rmse_z1": MetricLabel("RMSE z1", "rad", short="rmse z1", short_fmt="{:.3g}"),
    "max_abs_z1": MetricLabel("max |z1|", "rad", short_fmt="{:.3g}"),
    "max_abs_z1_late": MetricLabel("max |z1| after settle window", "rad"),
    "time_outside": MetricLabel("time outside envelope", "s", "{:.3g}", short="time outside"),
    "violations": MetricLabel("envelope violations", "-", "{}"),
    "min_margin_lower": MetricLabel("min margin to lower", "rad"),
    "min_margin_upper": MetricLabel("min margin to upper", "rad"),
    "max_abs_xi": MetricLabel("max |xi|", "-"),
    "max_abs_u0": MetricLabel("max |u0|", "V", short_fmt="{:.3g}"),
    "max_abs_u": MetricLabel("max |u|", "V"),
    "saturated_fraction": MetricLabel("saturated fraction", "-", "{:.3g}", short="sat. fraction", short_fmt="{:.2f}"),
}

#: Units of the metrics in neither ``LABELS`` nor ``RUN_LABELS`` (from ``metrics/core.py``'s docstrings), for table headers.
UNITS: dict[str, str] = {
    "iae_z1": "rad s", "itae_z1": "rad s^2", "settling_time": "s", "last_saturated": "s",
    "metrics_dt": "s", "barrier_crossing_time": "s",
    "control_energy": "V^2 s",  #: the integral of u^2 over the run, u in V
    "total_variation_u": "V",  #: the sum of |u(t_k+1) - u(t_k)|
}

#: Metrics that count (a whole number, printed without decimals): their names without the axis suffix.
COUNTS = ("violations",)


def is_count(metric: str) -> bool:
    """Whether a metric column (``violations_1``) counts events: its values are whole numbers."""
    base, _, axis = metric.rpartition("_")
    return (base if axis in ("1", "2") else metric) in COUNTS


def unit(metric: str) -> str | None:
    """The unit of a metric name without its axis suffix (``rmse_z1`` -> ``rad``; ``-`` dimensionless); None if unknown."""
    label = LABELS.get(metric) or RUN_LABELS.get(metric)
    return label.unit if label is not None else UNITS.get(metric)


#: Headline metrics for terminal summaries, Monte Carlo tables and run listings.
HEADLINE = ("rmse_z1", "max_abs_z1", "time_outside", "max_abs_u0", "saturated_fraction")
#: The rows of a run's summary table, in order.
SUMMARY = ("rmse_z1", "max_abs_z1", "max_abs_z1_late", "time_outside", "violations", "min_margin_lower",
           "min_margin_upper", "max_abs_xi", "max_abs_u0", "max_abs_u", "saturated_fraction")

#: Values a run has once, not per axis, by their name in ``metrics.json`` (``wall_time_s``
#: at its top level, the others under ``metrics``). Dhat estimates the bound of the disturbance on x2' (the robust
#: term Dhat tanh(z2/d0) of the control law enters the demanded acceleration), so it has the disturbance's unit, rad/s^2.
RUN_LABELS: dict[str, MetricLabel] = {
    "W_norm_peak": MetricLabel("peak ||What||_F", "-"),
    "W_norm_final": MetricLabel("final ||What||_F", "-"),
    "Dhat_peak": MetricLabel("peak |Dhat|", "rad/s^2"),
    "Dhat_final": MetricLabel("final Dhat", "rad/s^2"),
    "t_end": MetricLabel("t_end", "s", "{:.3f}"),
    "wall_time_s": MetricLabel("wall time", "s", "{:.2f}"),
}
#: The one-value rows of a run's summary table, after its status, in order.
SUMMARY_RUN = ("W_norm_peak", "W_norm_final", "Dhat_peak", "Dhat_final", "t_end", "wall_time_s")

#: The metrics a sweep may minimise (``objective=NAME``, a key of metrics.json's ``metrics``): the per-axis ones
#: for which lower is better, with their axis suffix (``rmse_z1_1``: pitch, ``rmse_z1_2``: yaw).
#: Each name also without its axis suffix (``rmse_z1``): the mean of its two axes.
_OBJECTIVE_NAMES = ("rmse_z1", "iae_z1", "itae_z1", "max_abs_z1", "max_abs_z1_late", "settling_time", "time_outside",
                    "violations", "max_abs_u0", "max_abs_u", "saturated_fraction", "control_energy", "total_variation_u")
OBJECTIVES = (*(f"{name}_{axis}" for name in _OBJECTIVE_NAMES for axis in (1, 2)), *_OBJECTIVE_NAMES)
