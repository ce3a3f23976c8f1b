"""The claims of the paper's Section 4, checked against simulated runs.

Each check is a pure function of the three cases' trajectories and gives a
verdict (``reproduced`` / ``not reproduced``) with the measured evidence. The
thresholds that turn the paper's words into numbers are stated in each claim.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heli_cli.metrics.core import outside_envelope
from heli_cli.sinks.markup import md_bold, md_table

#: The input limit of Cases 1 and 2 [V], used to judge Case 3's overshoot.
LIMIT = 24.0
#: The columns of every study's claims table.
CLAIM_COLUMNS = ("claim", "verdict", "evidence", "why not")


@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    reproduced: bool
    evidence: str
    reason: str = ""

    @property
    def verdict(self) -> str:
        return "reproduced" if self.reproduced else "not reproduced"


def _episodes(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """[start, end) time intervals where ``mask`` (n,) is true."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return [(float(t[s]), float(t[min(e, t.size - 1)])) for s, e in zip(starts, ends)]


def _margin(traj) -> tuple[float, float]:
    return float(np.min(traj["x1"] - traj["lower"])), float(np.min(traj["upper"] - traj["x1"]))


def _outside(traj) -> np.ndarray:
    return np.any(outside_envelope(traj["x1"], traj["lower"], traj["upper"]), axis=1)


def _saturated(traj) -> np.ndarray:
    return np.any(np.abs(traj["u"] - traj["u0"]) > 1e-9, axis=1)


def _barrier_note(c2) -> str:
    """What Case 2 (Case 1's loop without the barrier) says of the barrier's part in keeping Case 1 inside."""
    if c2 is None:
        return ""
    if _episodes(c2.t, _outside(c2)) or c2.status != "ok":
        return f"; Case 2 (no barrier) leaves the envelope or stops ({c2.status})"
    return (f"; Case 2 (the same loop without the barrier) stays inside too, min margin {min(_margin(c2)):.4f} rad: "
            "the barrier is not what keeps Case 1 inside in this run")


def case1_inside(c1, c2=None) -> Claim:
    """Case 1 stays inside; with ``c2`` (Case 2: no barrier), the evidence says whether the barrier had to act."""
    episodes = _episodes(c1.t, _outside(c1))
    lo, up = _margin(c1)
    ok = not episodes and c1.status == "ok"
    return Claim("case1_inside", "Case 1 never leaves the time-varying envelope (Fig. 2a, 2b).", ok,
                 f"status {c1.status}; {len(episodes)} excursions; min margin to lower {lo:.4f} rad, to upper {up:.4f} rad; "
                 f"max |xi| {np.max(np.abs(c1['xi'])):.3f}" + _barrier_note(c2),
                 "" if ok else f"the output leaves the envelope at t = {episodes[0][0]:.2f} s" if episodes else f"run ended {c1.status}")


def case1_saturation(c1) -> Claim:
    early = c1.t <= 5.0
    peak = float(np.max(np.abs(c1["u0"][early])))
    ok = peak > LIMIT and float(np.max(np.abs(c1["u"]))) <= LIMIT + 1e-9
    return Claim("case1_saturation", "Case 1 commands a large voltage at the start; the applied input stays within the limits (Fig. 2c, 2d); "
                 f"read as: max |u0| in the first 5 s beyond {LIMIT:g} V, max |u| within it.",
                 ok, f"max |u0| in the first 5 s {peak:.1f} V; max |u| {np.max(np.abs(c1['u'])):.1f} V (limit {LIMIT:g} V)",
                 "" if ok else "u0 stays within the limits" if peak <= LIMIT else "u exceeds the limits")


def case2_violations(c2) -> Claim:
    episodes = _episodes(c2.t, _outside(c2))
    early = [e for e in episodes if e[0] < 18.0]
    lo, up = _margin(c2)
    ok = len(early) >= 2
    after = c2.t >= 1.0
    after = after if after.any() else np.ones_like(after)  # a run shorter than 1 s: all of it
    return Claim("case2_violations", "Case 2 violates the constraint several times early in the run (Fig. 3a, 3b); "
                 "read as: at least 2 excursions starting before t = 18 s.", ok,
                 f"{len(episodes)} excursions ({len(early)} before 18 s); time outside {sum(b - a for a, b in episodes):.2f} s; "
                 f"min margin to lower {lo:.4f} rad, to upper {up:.4f} rad",
                 "" if ok else f"without the barrier the output still tracks within {np.max(np.abs(c2['z1'][after])):.4f} rad "
                 f"after 1 s, while the envelope leaves at least {min(np.min(c2['ka']), np.min(c2['kb'])):.2f} rad: "
                 "the printed gains and plant never push it to the bounds")


def case2_saturation_period(c2) -> Claim:
    sat = _saturated(c2)
    window = c2.t <= 18.0
    fraction = float(np.mean(sat[window])) if window.any() else 0.0
    last = float(c2.t[np.nonzero(sat)[0][-1]]) if sat.any() else float("nan")
    ok = sat.any() and 12.0 <= last <= 24.0 and fraction >= 0.25
    return Claim("case2_saturation_period", "Case 2's input is saturated over roughly 0-18 s (Fig. 3d); read as: the last "
                 "saturated instant lies in 12-24 s and at least 25 % of 0-18 s is saturated.", ok,
                 f"saturated {100 * fraction:.1f} % of 0-18 s; last saturated at t = {last:.3f} s",
                 "" if ok else "saturation lasts only the start-up transient, as in Case 1")


def case2_overshoot(c1, c2) -> Claim:
    over1 = float(np.sum(np.any(np.abs(c1["u0"]) > LIMIT, axis=1)) * np.median(np.diff(c1.t)))
    over2 = float(np.sum(np.any(np.abs(c2["u0"]) > LIMIT, axis=1)) * np.median(np.diff(c2.t)))
    p1, p2 = float(np.max(np.abs(c1["u0"]))), float(np.max(np.abs(c2["u0"])))
    ok = p2 > p1 and over2 > over1
    return Claim("case2_overshoot", "Case 2's controller output overshoots more, for longer, than Case 1's (Fig. 3c vs 2c).", ok,
                 f"max |u0| {p2:.1f} V vs {p1:.1f} V; time with |u0| > {LIMIT:g} V {over2:.3f} s vs {over1:.3f} s",
                 "" if ok else "Case 2's u0 is not larger or not longer beyond the limit than Case 1's")


def case3_overshoot(c3) -> Claim:
    early = c3.t <= 2.0
    i = int(np.argmax(np.max(np.abs(c3["u"][early]), axis=1)))
    peak = float(np.max(np.abs(c3["u"][early][i])))
    ok = peak > LIMIT
    return Claim("case3_overshoot", f"Case 3's input has a large early overshoot beyond the {LIMIT:g} V limit (Fig. 4c).", ok,
                 f"max |u| in the first 2 s {peak:.1f} V at t = {c3.t[early][i]:.3f} s", "" if ok else "u stays within the limit")


def case3_inside(c3) -> Claim:
    episodes = _episodes(c3.t, _outside(c3))
    lo, up = _margin(c3)
    ok = not episodes and c3.status == "ok"
    return Claim("case3_inside", "Case 3's output does not violate the constraint (Fig. 4a, 4b).", ok,
                 f"status {c3.status}; {len(episodes)} excursions; min margin to lower {lo:.4f} rad, to upper {up:.4f} rad",
                 "" if ok else "the output leaves the envelope" if episodes else f"run ended {c3.status}")


def check_claims(c1, c2, c3) -> list[Claim]:
    """Every claim of Section 4, from the three cases' trajectories."""
    return [case1_inside(c1, c2), case1_saturation(c1), case2_violations(c2), case2_saturation_period(c2),
            case2_overshoot(c1, c2), case3_overshoot(c3), case3_inside(c3)]


def claims_markdown(claims: list[Claim], header: str = "") -> str:
    lines = [header, ""] if header else []
    lines.append(md_table(CLAIM_COLUMNS,
                          [[c.text, md_bold(c.verdict), c.evidence, c.reason] for c in claims]))
    return "\n".join(lines) + "\n"
