"""The paper style of every heli figure, in one place.

Figures are built at their print size (``WIDTHS``: a single column 3.5 in, the full
text width of a two-column paper 7 in), so a font size in the style is its size in
print: nothing is scaled down when the figure goes into the paper. Every text is at
least ``MIN_FONT_PT``.

Runs get the colours of ``RUN_COLOURS`` (Okabe & Ito's colour-blind-safe set without
black and yellow, completed with two of Paul Tol's, so 8 colours) *and* the dash
patterns of ``RUN_DASHES``, so 8 runs differ in colour and line style both (and still
in print without colour, and where one run lies on top of another). More runs than a
legend can name share ``RUN_CMAP``, coloured by their swept value with a colour bar. The
reference is black dashed, never a run colour; envelopes and bounds are grey.
"""

from __future__ import annotations

import contextlib
import textwrap

#: Preset -> figure width [in].
WIDTHS = {"single": 3.5, "double": 7.0}
#: The smallest font size at print size [pt].
MIN_FONT_PT = 8.0

#: Colours of runs 1..8 (Okabe-Ito blue, vermillion, bluish green, reddish purple, orange,
#: sky blue; Tol's wine and olive).
RUN_COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#882255", "#999933")
#: Line styles of runs 1..8: solid first, then dash patterns a solid line shows through.
RUN_DASHES = ("-", (0, (5, 2)), (0, (1, 1.2)), (0, (6, 1.5, 1, 1.5)), (0, (3, 1.5)),
              (0, (6, 1.5, 1, 1.5, 1, 1.5)), (0, (2, 2.5)), (0, (8, 2)))
#: The colour map of many runs coloured by their swept value (perceptually uniform, colour-blind safe).
RUN_CMAP = "viridis"
#: The reference x_d: black dashed (drawn above the runs).
REFERENCE = dict(color="black", lw=0.9, ls=(0, (4, 2)), zorder=4)
#: A time-varying bound (envelope edge, -ka, kb): a thin grey line over a light grey band.
BOUND = dict(color="0.45", lw=0.7)
BAND = dict(color="0.92", lw=0)
#: Saturation limits: a thin dark dash-dot line.
LIMIT = dict(color="0.25", lw=0.7, ls="-.")

_RC = {
    "font.size": 8.0,
    "axes.titlesize": 8.0,
    "axes.labelsize": 8.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 8.0,
    "legend.title_fontsize": 8.0,
    "figure.titlesize": 8.0,
    "figure.labelsize": 8.0,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 2.5,
    "ytick.major.size": 2.5,
    "lines.linewidth": 1.1,
    "grid.linewidth": 0.3,
    "grid.color": "0.85",
    "axes.grid": True,
    "legend.frameon": False,
    "legend.handlelength": 2.8,
    "legend.columnspacing": 1.2,
    "mathtext.fontset": "dejavusans",
    "pdf.fonttype": 42,  # TrueType in the PDF: the text stays text for the journal
    "savefig.dpi": 200,
}


def width_inches(width: str) -> float:
    """The print width [in] of a preset; ``ValueError`` naming the presets otherwise."""
    try:
        return WIDTHS[width]
    except KeyError:
        raise ValueError(f"width must be one of {', '.join(WIDTHS)}, got {width!r}") from None


@contextlib.contextmanager
def paper_style():
    """matplotlib settings of the paper style (fonts at print size, thin lines, no legend frame)."""
    import matplotlib

    matplotlib.use("Agg")
    with matplotlib.rc_context(_RC):
        yield


def run_style(k: int) -> dict:
    """Colour and line style of the ``k``-th run (from 0): distinct pairs for up to 64 runs,
    distinct colours *and* distinct line styles for up to 8."""
    n = len(RUN_COLOURS)
    return dict(color=RUN_COLOURS[k % n], ls=RUN_DASHES[(k + k // n) % len(RUN_DASHES)])


def differing_overrides(overrides: list[list[str]]) -> tuple[list[str], str]:
    """Legend labels and the shared line for runs given by their override lists.

    A key with the same value in every run goes once into the shared line; the labels
    keep only the keys whose values differ (a run without the key shows ``key=(default)``).
    Output-only keys (``output.``, ``rerun.``, ``hydra.``) change no curve and are left out.
    ``[["case=1", "sim.T=5"], ["case=3", "sim.T=5"]]`` -> ``(["case=1", "case=3"], "sim.T=5")``.
    """
    parsed = [dict(_split(o) for o in run if not _output_only(o)) for run in overrides]
    keys = list(dict.fromkeys(k for run in parsed for k in run))
    shared = [k for k in keys if len(parsed) and all(k in run for run in parsed)
              and len({run[k] for run in parsed}) == 1]
    differ = [k for k in keys if k not in shared]
    labels = [" ".join(f"{k}={run.get(k, '(default)')}" for k in differ) or "defaults" for run in parsed]
    return labels, " ".join(f"{k}={parsed[0][k]}" for k in shared)


def swept_value(overrides: list[list[str]]) -> tuple[str, list[float]] | None:
    """(key, one number per run) when exactly one key differs between the runs and each run gives it a number
    (``controller.sample_time=0.01``, ...), else None: what a colour bar of many runs can show."""
    parsed = [dict(_split(o) for o in run if not _output_only(o)) for run in overrides]
    keys = list(dict.fromkeys(k for run in parsed for k in run))
    differ = [k for k in keys if len({run.get(k) for run in parsed}) > 1]
    if len(differ) != 1:
        return None
    try:
        return differ[0], [float(run[differ[0]]) for run in parsed]
    except (KeyError, ValueError):
        return None


def _split(override: str) -> tuple[str, str]:
    key, _, value = str(override).partition("=")
    return key.lstrip("+~"), value.replace('"', "").replace("'", "")


def _output_only(override: str) -> bool:
    return str(override).lstrip("+~").startswith(("output.", "rerun.", "hydra."))


def wrap(text: str, width_in: float) -> str:
    """``text`` broken into lines that fit ``width_in`` at 8 pt (about 0.075 in a character)."""
    return "\n".join(textwrap.wrap(text, max(20, int(width_in / 0.075)))) if text else text
