"""What each metric is called and measured in, for every table that shows one.

A metric of ``heli_cli.metrics.core.compute_metrics`` is per axis: the name here
(``rmse_z1``) gets ``_1`` (pitch) or ``_2`` (yaw) in a run's metrics. ``header``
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

#: Units of the metrics without a label of their own (``metrics/core.py``'s docstrings), for table headers.
UNITS: dict[str, str] = {
    "iae_z1": "rad s", "itae_z1": "rad s^2", "settling_time": "s", "last_saturated": "s", "t_end": "s",
    "metrics_dt": "s", "barrier_crossing_time": "s", "wall_time_s": "s",
}


def unit(metric: str) -> str | None:
    """The unit of a metric name without its axis suffix (``rmse_z1`` -> ``rad``; ``-`` dimensionless); None if unknown."""
    if metric in LABELS:
        return LABELS[metric].unit
    return UNITS.get(metric)


#: Headline metrics for terminal summaries, Monte Carlo tables and run listings.
HEADLINE = ("rmse_z1", "max_abs_z1", "time_outside", "max_abs_u0", "saturated_fraction")
#: The rows of a run's summary table, in order.
SUMMARY = ("rmse_z1", "max_abs_z1", "max_abs_z1_late", "time_outside", "violations", "min_margin_lower",
           "min_margin_upper", "max_abs_xi", "max_abs_u0", "max_abs_u", "saturated_fraction")
