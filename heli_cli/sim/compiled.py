"""Compiled fixed-step RK4 for the closed loop (numba, cached on disk).

The same numbers as the numpy reference ``integrate.simulate_rk4``, up to
rounding (tests/sim/test_compiled.py checks every recorded signal to 1e-9):

- The scenario (reference, envelope, disturbance) depends on time only. It is
  evaluated in numpy by the scenario objects themselves, chunk by chunk, at the
  three RK4 stage times of every step, ``k dt``, ``k dt + dt/2`` and
  ``k dt + dt``, formed exactly as the numpy path forms them (so a
  discontinuous disturbance switches at the same stage). Every scenario option
  therefore works here without being written in numba.
- The kernel integrates a chunk on those tables: plant (1)-(7), controller
  (26)-(35) or (52), saturation (10). It stops at the same step with the same
  status as the numpy path (``diverged``, ``barrier_crossed``), and writes the
  recorded signals of ``integrate.record`` for every ``log_every``-th state
  (evaluated at the stage time ``k dt + dt``, equal to the output-grid time up
  to rounding). Memory is bounded by the output grid and one chunk, never by
  the number of steps.
- The step metrics (sim/step_metrics.py: envelope, barrier and saturation
  from every step's sample) are reduced in the kernel as it makes each
  sample (``reduce_sample``, compiled without fast-math: numpy's rounding, so
  the same numbers as ``StepReducer`` on the same samples, tested bit for
  bit), into ``StepReducer.running()``'s vector, which carries the running
  sums, extremes and the last two samples from chunk to chunk. No step rows
  are stored (a row per step would cost numpy temporaries and page faults
  on every run).
- The RBF activations use ``_exp_nonpositive``, a branch-free, call-free exp
  (libm's exp is a call per node, which would dominate the run time); its relative
  error is below 2 ulp + 5e-17 |v| (tested; reassociation may merge the two
  parts of ln 2 of the reduction, hence the |v| term).
- The kernel is one function whose hot loop calls no function that takes a
  shared array: numba increfs every array argument of such a call on entry and
  decrefs it on exit, atomic operations on counters that the batch threads
  share (the path table), which a stage function called four times a step
  would pay on every stage. The one array-taking
  call, ``reduce_sample`` once a step, takes the run's own vectors (no other
  thread touches their counters) and LLVM inlines it (no call in the
  kernel's assembly). A step evaluates the
  closed loop four times (RK4 stages) and, on a recorded step, once more for
  the signals, all through the same code, so the compiled code stays small.
- Per stage, one pass over the nodes (vectorised, 4 doubles per
  instruction) computes the activation (31), its exp, W^T phi of (33) and the
  weight law (34) into the next stage's state and the RK4 sum.
- Arithmetic is rearranged where only rounding changes (measured against the
  numpy path: at most ~1e-12 on a 40 s Case 1 run): the weights are held as
  two contiguous columns (``kernel_state``); |Z - c|^2 of (31) is expanded so
  that its time-only part (x_d', x_d'') and kbar of (27) are computed once
  per table row and reused by the stages at that time; the constants of
  (1)-(7) are precomputed and u0 is solved by Cramer's rule; each stage adds
  its rate into the next state directly (no stored stage rates); the stop
  test is one branch-free pass.

numba is imported only here (and in ``numba_private``, which loads the cached
kernel without numba's compiler registries), and this module only when the
compiled path runs, so ``heli --help`` does not pay for it. The first call in a fresh install
compiles the kernel (a few seconds, once per install; benchmarks/RESULTS.md
has the figures) and caches it in numba's cache folder (``__pycache__``, or
``NUMBA_CACHE_DIR``); later processes load it from disk. A cache that cannot be
loaded (garbage or truncated ``.nbi``/``.nbc`` files) is detected by the failing
load: heli removes its own kernel's cache files, recompiles, says so on stderr
and keeps the note for the run's ``warnings`` (``cache_warnings``); if the
files cannot be removed it compiles without the disk cache.
"""

from __future__ import annotations

import os
import sys
import threading

import numpy as np
from llvmlite import ir as llvm_ir
from numba import njit, types
from numba.extending import intrinsic, is_jitted

from heli_cli.sim.numba_private import cache_file_names, load_cached, uncached_copy
from heli_cli.sim.step_metrics import RUNNING_OFFSETS, STEP_COLUMNS, finish, reducer_for
from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.solver import SolverSettings, record, stop_reason
from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory

#: Columns of the time-only path table (pairs pitch, yaw); the disturbance d is a table of its own.
PATH_COLUMNS = ("xd", "xd_dot", "xd_ddot", "lower", "upper", "lower_dot", "upper_dot")
#: Columns of the kernel's signal rows: AXIS_SIGNALS as _1, _2 pairs, then SCALAR_SIGNALS.
SIGNAL_COLUMNS = tuple(f"{n}_{i}" for n in AXIS_SIGNALS for i in (1, 2)) + SCALAR_SIGNALS
#: Layout of the float parameter vector of ``pack_loop``.
_PLANT, _NOMINAL = 0, 11
(_C1, _C2, _GAMMA, _GAMMA1, _ETA1, _GAMMA2, _ETA2, _D0, _J, _WIDTH,
 _SAT_LOW, _SAT_HIGH, _THRESHOLD) = (22, 24, 26, 28, 29, 30, 31, 32, 33, 34, 35, 37, 39)
#: Derived constants: 1/d0, -1/(2 b^2), then per model (plant, nominal) ml^2, 1/J_p, M g l, K_pp/J_p,
#: K_py/J_p, 2 ml^2, J_yy, with J_p = J_opp + ml^2 (the pitch inertia of (1)).
_INV_D0, _SCALE, _PLANT_K, _NOMINAL_K, N_PARAMS = 40, 41, 42, 49, 56
#: Rows of the network table of ``pack_loop``.
NET_ROWS = 11
#: Kernel status codes, in order.
STATUS_NAMES = ("ok", "diverged", "barrier_crossed")
#: Steps per chunk: bounds the scenario tables (about 2.3 rows of 16 floats per step).
DEFAULT_CHUNK_STEPS = 20_000

#: LLVM fast-math flags: fuse multiply-adds, reassociate sums, reciprocals; never assume finite values
_FM = {"contract", "reassoc", "arcp", "nsz"}
_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # fdlibm's split of ln 2: k * _LN2_HI is exact
_LN2_LO = 1.90821492927058770002e-10
#: Offsets into the running step reduction (step_metrics.RUNNING_FIELDS), as constants numba can fold
_R = RUNNING_OFFSETS
_R_SATURATE, _R_LOW, _R_HIGH, _R_T0 = _R["saturate"], _R["low"], _R["high"], _R["t0"]
_R_HAS_PREV, _R_PREV_T, _R_PREV = _R["has_prev"], _R["prev_t"], _R["prev"]
_R_HAS_BEFORE, _R_BEFORE_T, _R_BEFORE = _R["has_before"], _R["before_t"], _R["before"]
_R_OUT_STEPS, _R_OUT_PART, _R_SAT_STEPS, _R_SAT_PART = (_R["outside_steps"], _R["outside_part"],
                                                        _R["saturated_steps"], _R["saturated_part"])
_R_VIOLATIONS, _R_MIN_LOWER, _R_MIN_UPPER, _R_MAX_XI = _R["violations"], _R["min_lower"], _R["min_upper"], _R["max_xi"]
_R_LAST_SAT, _R_LAST_SAT_NOW = _R["last_sat"], _R["last_sat_now"]


def pack_loop(loop: ClosedLoop, threshold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(float parameters, int flags, network table) for the kernel.

    The network table (NET_ROWS, m) holds the RBF centres regrouped by what
    their inputs depend on: rows 0-5 the state-dependent inputs (x1, x2,
    alpha), rows 6-9 the time-only inputs (x_d', x_d''), row 10 |c_k|^2.
    """
    c = loop.controller
    g = c.gains
    p = np.zeros(N_PARAMS)
    p[_PLANT:_PLANT + 11] = loop.plant.as_array()
    p[_NOMINAL:_NOMINAL + 11] = c.nominal.as_array()
    p[_C1:_C1 + 2], p[_C2:_C2 + 2], p[_GAMMA:_GAMMA + 2] = g.c1, g.c2, g.gamma
    p[[_GAMMA1, _ETA1, _GAMMA2, _ETA2, _D0, _J]] = g.Gamma1, g.eta1, g.Gamma2, g.eta2, g.d0, g.j
    p[_WIDTH] = c.network.width
    if loop.saturation is not None:
        p[_SAT_LOW:_SAT_LOW + 2], p[_SAT_HIGH:_SAT_HIGH + 2] = loop.saturation.low, loop.saturation.high
    p[_THRESHOLD] = threshold
    # constants of (1)-(7) per model, so the kernel multiplies instead of dividing on every stage
    p[_INV_D0] = 1.0 / g.d0
    p[_SCALE] = -1.0 / (2.0 * c.network.width**2)
    for base, params in ((_PLANT_K, loop.plant), (_NOMINAL_K, c.nominal)):
        ml2 = params.M_o * params.l_o**2
        inv_jp = 1.0 / (params.J_opp + ml2)
        p[base:base + 7] = (ml2, inv_jp, params.M_o * params.g_o * params.l_o, params.K_opp * inv_jp,
                            params.K_opy * inv_jp, 2.0 * ml2, params.J_oyy)
    ct = np.asarray(c.network.centres, dtype=float).T
    net = np.empty((NET_ROWS, ct.shape[1]))
    net[0:6] = ct[[0, 1, 2, 3, 8, 9]]
    net[6:10] = ct[4:8]
    net[10] = np.sum(ct**2, axis=0)
    flags = np.array([c.uses_barrier, c.compensates_saturation, loop.saturation is not None], dtype=np.int64)
    return p, flags, net


def kernel_state(s: np.ndarray, m: int) -> np.ndarray:
    """The closed-loop state in the kernel's order: x1, x2, W[:, 0], W[:, 1], Dhat.

    Each weight column is contiguous so the per-node loops read it with unit stride.
    """
    return np.concatenate([s[:4], s[4:4 + 2 * m:2], s[5:4 + 2 * m:2], s[4 + 2 * m:]])


def stage_times(dt: float, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
    """RK4 stage times of steps k0..k1-1 [s], rounded as the numpy path rounds them.

    Returns (times, index): step k's stages are at ``times[index[k - k0]]``,
    ``k dt``, ``k dt + dt/2`` and ``k dt + dt``. The last equals the next step's
    ``(k+1) dt`` in about two steps of three; only the others get rows of their
    own, so the scenario is evaluated about 2.3 times per step instead of 3.
    """
    n = k1 - k0
    ta = np.arange(k0, k1 + 1, dtype=float) * dt
    tb = ta[:-1] + 0.5 * dt
    tc = ta[:-1] + dt
    odd = np.nonzero(tc != ta[1:])[0]
    index = np.empty((n, 3), dtype=np.int64)
    index[:, 0] = np.arange(n)
    index[:, 1] = np.arange(n + 1, 2 * n + 1)
    index[:, 2] = np.arange(1, n + 1)
    index[odd, 2] = 2 * n + 1 + np.arange(odd.size)
    return np.concatenate([ta, tb, tc[odd]]), index


def path_table(loop: ClosedLoop, t: np.ndarray) -> np.ndarray:
    """Reference and envelope at times ``t`` [s]: shape (len(t), 14), see PATH_COLUMNS."""
    out = np.empty((t.size, 14))
    out[:, 0:2], out[:, 2:4], out[:, 4:6] = loop.reference.evaluate(t)
    out[:, 6:8], out[:, 8:10], out[:, 10:12], out[:, 12:14] = loop.envelope.evaluate(t)
    return out


def disturbance_table(loop: ClosedLoop, t: np.ndarray) -> np.ndarray:
    """d(t) [rad/s^2], shape (len(t), 2)."""
    return np.ascontiguousarray(loop.disturbance.evaluate(t), dtype=float)


@intrinsic
def _float_from_bits(typingctx, bits):
    """The float64 whose IEEE-754 bit pattern is the int64 ``bits`` (a register move; vectorises)."""
    if not isinstance(bits, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], llvm_ir.DoubleType())

    return types.float64(types.int64), codegen


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _exp_nonpositive(v):
    """exp(v) for v <= 0 (below -708 gives exp(-708) ~ 3e-308 instead of a subnormal); scalars only.

    Cody-Waite reduction v = n ln2 + r, |r| <= ln2/2, then a degree-11
    polynomial (Chebyshev fit of exp on [-ln2/2, ln2/2] made with mpmath at 40
    digits: relative error 1.7e-17 with the coefficients rounded to double;
    Taylor needs degree 13 for that), 2^n built in the exponent bits.
    Branch-free and call-free, so a loop over nodes that calls it vectorises.
    """
    v = v if v > -708.0 else -708.0
    n = np.floor(v * _LOG2E + 0.5)
    r = (v - n * _LN2_HI) - n * _LN2_LO
    q = 2.5110037605963777e-08
    q = q * r + 2.763263963904103e-07
    q = q * r + 2.755724091857897e-06
    q = q * r + 2.4801485482328494e-05
    q = q * r + 0.00019841269890047113
    q = q * r + 0.0013888888952314775
    q = q * r + 0.008333333333319601
    q = q * r + 0.0416666666664881
    q = q * r + 0.1666666666666668
    q = q * r + 0.5000000000000019
    q = q * r + 1.0
    return (q * r + 1.0) * _float_from_bits((np.int64(n) + 1023) << 52)


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _xi(z1, ka, kb):
    """xi of (23), the active side selected (as barrier.normalised_error)."""
    return z1 / kb if z1 > 0 else z1 / ka


@njit(cache=True, nogil=True, error_model="numpy")
def _fraction(a, b):
    """Where in a step (0..1) a margin, linear from a to b, meets 0 (0.5 if undefined): step_metrics._fraction."""
    f = a / (a - b)
    return min(max(f, 0.0), 1.0) if np.isfinite(f) else 0.5


@njit(cache=True, nogil=True, error_model="numpy")
def reduce_sample(red, t, row):
    """Feed one step sample (time t [s], row as step_metrics.STEP_COLUMNS) to the running reduction ``red``.

    ``red`` is ``StepReducer.running()``'s vector, updated in place:
    ``StepReducer.add`` of one row, sample by sample. Compiled without
    fast-math, so every sum, product and quotient is rounded as numpy rounds
    it; counts and extremes are exact, NaN propagates as in np.minimum.
    """
    first = red[_R_HAS_PREV] == 0.0
    t_prev = red[_R_PREV_T]
    if first:
        red[_R_T0] = t
    saturate = red[_R_SATURATE] != 0.0
    for i in range(2):
        env = np.minimum(row[i], row[2 + i])  # on or outside a bound when <= 0
        sat_g = np.minimum(red[_R_HIGH + i] - row[6 + i], row[6 + i] - red[_R_LOW + i]) if saturate else np.inf
        out, sat = env <= 0.0, sat_g < 0.0
        if first:
            if out:
                red[_R_VIOLATIONS + i] += 1.0
        else:
            p = _R_PREV
            env0 = np.minimum(red[p + i], red[p + 2 + i])
            sat_g0 = (np.minimum(red[_R_HIGH + i] - red[p + 6 + i], red[p + 6 + i] - red[_R_LOW + i])
                      if saturate else np.inf)
            out0, sat0 = env0 <= 0.0, sat_g0 < 0.0
            dt = t - t_prev
            if out0 and out:
                red[_R_OUT_STEPS + i] += 1.0
            elif out0 != out:
                f = _fraction(env0, env)
                red[_R_OUT_PART + i] += (f if out0 else 1.0 - f) * dt
                if out:
                    red[_R_VIOLATIONS + i] += 1.0
            if sat0 and sat:
                red[_R_SAT_STEPS + i] += 1.0
            elif sat0 != sat:
                f = _fraction(sat_g0, sat_g)
                red[_R_SAT_PART + i] += (f if sat0 else 1.0 - f) * dt
                if sat0:  # a saturated episode ended within this step
                    red[_R_LAST_SAT + i] = np.maximum(red[_R_LAST_SAT + i], t_prev + f * (t - t_prev))
        red[_R_MIN_LOWER + i] = np.minimum(red[_R_MIN_LOWER + i], row[i])
        red[_R_MIN_UPPER + i] = np.minimum(red[_R_MIN_UPPER + i], row[2 + i])
        red[_R_MAX_XI + i] = np.maximum(red[_R_MAX_XI + i], abs(row[4 + i]))
        red[_R_LAST_SAT_NOW + i] = 1.0 if sat else 0.0
    if not first:
        red[_R_HAS_BEFORE] = 1.0
        red[_R_BEFORE_T] = t_prev
        for c in range(8):
            red[_R_BEFORE + c] = red[_R_PREV + c]
    red[_R_HAS_PREV] = 1.0
    red[_R_PREV_T] = t
    for c in range(8):
        red[_R_PREV + c] = row[c]


# One function with no calls that take shared arrays: numba increfs every array argument of a call on
# entry and decrefs it on exit, atomic operations on counters that the batch threads share (the
# path table), which a call per stage would pay four times a step. The helpers above take scalars,
# except reduce_sample (once a step, on this run's own vectors; LLVM inlines it).
@njit(cache=True, nogil=True, fastmath=_FM, error_model="numpy")
def rk4_chunk(s, n_steps, dt, log_every, path, dist, index, p, flags, net, sig, log_first, red, k0):
    """Advance s (kernel order, see kernel_state) in place by up to n_steps RK4 steps on a chunk's tables.

    Step k's stages (times k dt, k dt + dt/2, k dt + dt) read rows
    ``index[k]`` of ``path`` and ``dist``. Writes a row of ``sig`` for the initial state if ``log_first``,
    after every ``log_every``-th step, and for a finite stopping state. Feeds the step sample
    (step_metrics.STEP_COLUMNS) of the state at the start of every step, at time (k0 + k) dt for the
    chunk's step k, to the running reduction ``red`` (``reduce_sample``; k0: the chunk's first step).
    Returns (status code, steps taken, rows written).

    Every evaluation of the closed loop (four RK4 stages per step, and the
    recorded signals) is the same code: pass j = 1..4 of a step is a stage,
    pass j = 0 records the signals of integrate.record at the current state.
    """
    n = s.size
    m = net.shape[1]
    nd = 4 + 2 * m  # index of Dhat
    if n_steps == 0:
        return 0, 0, 0
    tmp = s.copy()  # the state a stage evaluates
    sample = np.empty(len(STEP_COLUMNS))
    acc = s.copy()  # s + sum of w f over the stages so far: the next state
    rowc = np.empty(m)  # time-only part of the exponent of (31) per node, at table row cached_row
    cached_row = -1
    kbar1 = 0.0
    kbar2 = 0.0
    barrier, compensate, saturate = flags[0] != 0, flags[1] != 0, flags[2] != 0
    c11, c12, c21, c22, gm1, gm2 = p[_C1], p[_C1 + 1], p[_C2], p[_C2 + 1], p[_GAMMA], p[_GAMMA + 1]
    G1, e1, G2, e2, inv_d0, jgain = p[_GAMMA1], p[_ETA1], p[_GAMMA2], p[_ETA2], p[_INV_D0], p[_J]
    scale, threshold = p[_SCALE], p[_THRESHOLD]
    sat_lo1, sat_lo2, sat_hi1, sat_hi2 = p[_SAT_LOW], p[_SAT_LOW + 1], p[_SAT_HIGH], p[_SAT_HIGH + 1]
    # (1)-(7) per model: ml^2, 1/J_p, M g l, K_pp/J_p, K_py/J_p, 2 ml^2, J_yy, pitch and yaw friction, K_yp, K_yy
    o, q = _NOMINAL, _NOMINAL_K
    nm_ml2, nm_ijp, nm_mgl, nm_b11, nm_b12 = p[q], p[q + 1], p[q + 2], p[q + 3], p[q + 4]
    nm_2ml2, nm_jyy = p[q + 5], p[q + 6]
    nm_fp, nm_fy, nm_kyp, nm_kyy = p[o + 3], p[o + 4], p[o + 8], p[o + 9]
    o, q = _PLANT, _PLANT_K
    pl_ml2, pl_ijp, pl_mgl, pl_b11, pl_b12 = p[q], p[q + 1], p[q + 2], p[q + 3], p[q + 4]
    pl_2ml2, pl_jyy = p[q + 5], p[q + 6]
    pl_fp, pl_fy, pl_kyp, pl_kyy = p[o + 3], p[o + 4], p[o + 8], p[o + 9]
    rows = 0
    k = 0
    code = 0
    rec = log_first
    rec_row = index[0, 0]
    done = False
    while True:
        for j in range(5):
            w = 0.0
            cstep = 0.0
            if j == 0:
                if not rec:
                    continue
                row = rec_row
            elif done:
                break
            else:
                row = index[k, 0] if j == 1 else (index[k, 2] if j == 4 else index[k, 1])
                w = dt / 6.0 if j == 1 or j == 4 else dt / 3.0
                cstep = 0.5 * dt if j < 3 else dt
            if row != cached_row:
                # once per table row, reused by the stages at that time: rowc[i] = s (|c_i|^2 + |z_t|^2
                # - 2 z_t . c_t,i) with z_t = (x_d', x_d''), s = -1/(2 b^2); kbar of (27)
                t0, t1, t2, t3 = path[row, 2], path[row, 3], path[row, 4], path[row, 5]
                qt = t0 * t0 + t1 * t1 + t2 * t2 + t3 * t3
                for i in range(m):
                    rowc[i] = scale * (net[10, i] + qt - 2.0 * (t0 * net[6, i] + t1 * net[7, i] + t2 * net[8, i]
                                                               + t3 * net[9, i]))
                if barrier:
                    xd, xdd = path[row, 0], path[row, 2]
                    ka, kb = xd - path[row, 6], path[row, 8] - xd
                    kbar1 = np.sqrt(gm1 + ((path[row, 12] - xdd) / kb) ** 2 + ((xdd - path[row, 10]) / ka) ** 2)
                    xd, xdd = path[row, 1], path[row, 3]
                    ka, kb = xd - path[row, 7], path[row, 9] - xd
                    kbar2 = np.sqrt(gm2 + ((path[row, 13] - xdd) / kb) ** 2 + ((xdd - path[row, 11]) / ka) ** 2)
                cached_row = row
            # the controller (26)-(35) or (52) at tmp and this row
            x11, x12, x21, x22, Dhat = tmp[0], tmp[1], tmp[2], tmp[3], tmp[nd]
            xd1, xd2, xdd1, xdd2 = path[row, 0], path[row, 1], path[row, 2], path[row, 3]
            lo1, lo2, up1, up2 = path[row, 6], path[row, 7], path[row, 8], path[row, 9]
            z11, z12 = x11 - xd1, x12 - xd2
            ka1, ka2, kb1, kb2 = xd1 - lo1, xd2 - lo2, up1 - xd1, up2 - xd2
            if barrier:
                a1 = xdd1 - (c11 + kbar1) * z11
                a2 = xdd2 - (c12 + kbar2) * z12
                # (29): select the active side (as barrier.coupling_gain); the other one may be 0/0
                cp1 = z11 / ((kb1 * kb1 if z11 > 0 else ka1 * ka1) - z11 * z11)
                cp2 = z12 / ((kb2 * kb2 if z12 > 0 else ka2 * ka2) - z12 * z12)
            else:
                a1 = xdd1 - c11 * z11
                a2 = xdd2 - c12 * z12
                cp1, cp2 = z11, z12
            z21, z22 = x21 - a1, x22 - a2
            # |Z - c_i|^2 = |c_i|^2 + |z_t|^2 - 2 z_t.c_t + |z_s|^2 - 2 z_s.c_s: the time-only part is rowc,
            # so an evaluation costs 6 multiply-adds per node instead of 10 differences and squares
            base = scale * (x11 * x11 + x12 * x12 + x21 * x21 + x22 * x22 + a1 * a1 + a2 * a2)
            w0, w1, w2, w3, w4, w5 = (-2.0 * scale * x11, -2.0 * scale * x12, -2.0 * scale * x21,
                                      -2.0 * scale * x22, -2.0 * scale * a1, -2.0 * scale * a2)
            # before the node loop, so that these calls run while the loop starts (they do not depend on it)
            if compensate:
                sq1 = np.tanh(z21 * inv_d0)
                sq2 = np.tanh(z22 * inv_d0)
                r1, r2 = Dhat * sq1, Dhat * sq2
                Dhat_dot = G2 * ((z21 * sq1 + z22 * sq2) - e2 * Dhat)
            else:
                r1, r2 = jgain * z21, jgain * z22
                Dhat_dot = 0.0
            c = np.cos(x11)
            sc = np.sin(x11) * c
            # one pass over the nodes: activation phi_i of (31), W^T phi of (33), and in a stage the
            # weight law (34): acc += w f, tmp <- s + cstep f (tmp's weights are read before written)
            gz1, gz2, ge = G1 * z21, G1 * z22, G1 * e1  # (34): W_i' = Gamma1 (phi_i z2 - eta1 W_i)
            l1 = 0.0
            l2 = 0.0
            if j == 0:
                for i in range(m):
                    ph = _exp_nonpositive((rowc[i] + base) + (w0 * net[0, i] + w1 * net[1, i] + w2 * net[2, i]
                                                              + w3 * net[3, i] + w4 * net[4, i] + w5 * net[5, i]))
                    l1 += tmp[4 + i] * ph
                    l2 += tmp[4 + m + i] * ph
            else:
                for i in range(m):
                    ph = _exp_nonpositive((rowc[i] + base) + (w0 * net[0, i] + w1 * net[1, i] + w2 * net[2, i]
                                                              + w3 * net[3, i] + w4 * net[4, i] + w5 * net[5, i]))
                    wa, wb = tmp[4 + i], tmp[4 + m + i]
                    l1 += wa * ph
                    l2 += wb * ph
                    fa = gz1 * ph - ge * wa
                    fb = gz2 * ph - ge * wb
                    acc[4 + i] += w * fa
                    acc[4 + m + i] += w * fb
                    tmp[4 + i] = s[4 + i] + cstep * fa
                    tmp[4 + m + i] = s[4 + m + i] + cstep * fb
            # nominal model (6)-(7) with the controller's parameters
            inv_jy = 1.0 / (nm_jyy + nm_ml2 * c * c)
            n1 = (-nm_mgl * c - nm_fp * x21 - nm_ml2 * x22 * x22 * sc) * nm_ijp
            n2 = (-nm_fy * x22 + nm_2ml2 * x22 * x21 * sc) * inv_jy
            dm1 = n1 + l1 + r1 + cp1 + c21 * z21
            dm2 = n2 + l2 + r2 + cp2 + c22 * z22
            # u0 = -M^-1 demand by Cramer's rule: M is 2 x 2 and far from singular (det M ~ 1 (rad/s^2/V)^2
            # in Table 1, bounded by plant.input_matrix_determinant_bound), so one reciprocal is enough
            ma, mb, mc, md = nm_b11, nm_b12, nm_kyp * inv_jy, nm_kyy * inv_jy
            inv_det = 1.0 / (ma * md - mb * mc)
            u01 = -(md * dm1 - mb * dm2) * inv_det
            u02 = -(ma * dm2 - mc * dm1) * inv_det
            if saturate:
                u1 = min(max(u01, sat_lo1), sat_hi1)
                u2 = min(max(u02, sat_lo2), sat_hi2)
            else:
                u1, u2 = u01, u02
            # the true plant (1)-(4)
            inv_jy = 1.0 / (pl_jyy + pl_ml2 * c * c)
            n1 = (-pl_mgl * c - pl_fp * x21 - pl_ml2 * x22 * x22 * sc) * pl_ijp
            n2 = (-pl_fy * x22 + pl_2ml2 * x22 * x21 * sc) * inv_jy
            acc1 = n1 + (pl_b11 * u1 + pl_b12 * u2) + dist[row, 0]
            acc2 = n2 + (pl_kyp * inv_jy * u1 + pl_kyy * inv_jy * u2) + dist[row, 1]
            if j == 0:
                # the signals of integrate.record (columns SIGNAL_COLUMNS)
                xi1, xi2 = _xi(z11, ka1, kb1), _xi(z12, ka2, kb2)
                sig[rows, 0], sig[rows, 1], sig[rows, 2], sig[rows, 3] = x11, x12, x21, x22
                sig[rows, 4], sig[rows, 5], sig[rows, 6], sig[rows, 7] = xd1, xd2, xdd1, xdd2
                sig[rows, 8], sig[rows, 9], sig[rows, 10], sig[rows, 11] = lo1, lo2, up1, up2
                sig[rows, 12], sig[rows, 13], sig[rows, 14], sig[rows, 15] = ka1, ka2, kb1, kb2
                sig[rows, 16], sig[rows, 17], sig[rows, 18], sig[rows, 19] = z11, z12, z21, z22
                sig[rows, 20], sig[rows, 21], sig[rows, 22], sig[rows, 23] = xi1, xi2, a1, a2
                sig[rows, 24], sig[rows, 25], sig[rows, 26], sig[rows, 27] = u01, u02, u1, u2
                sig[rows, 28], sig[rows, 29] = dist[row, 0], dist[row, 1]
                wsq = 0.0
                for i in range(2 * m):
                    wsq += tmp[4 + i] ** 2
                sig[rows, 30] = np.sqrt(wsq)
                sig[rows, 31] = Dhat
                if barrier:
                    v1 = 0.5 * np.log(1.0 / (1.0 - xi1**2)) + 0.5 * np.log(1.0 / (1.0 - xi2**2))
                else:
                    v1 = 0.5 * (z11**2 + z12**2)
                sig[rows, 32] = v1 + 0.5 * (z21**2 + z22**2)
                rows += 1
                continue
            if j == 1:  # the step sample of the state at the step's start (tmp is s here)
                sample[0], sample[1] = x11 - lo1, x12 - lo2
                sample[2], sample[3] = up1 - x11, up2 - x12
                sample[4], sample[5] = _xi(z11, ka1, kb1), _xi(z12, ka2, kb2)
                sample[6], sample[7] = u01, u02
                reduce_sample(red, (k0 + k) * dt, sample)
            # the rest of ds/dt (ClosedLoop.rhs): x1' = x2, x2' of (1)-(4), Dhat' of (35)
            acc[0] += w * x21
            acc[1] += w * x22
            acc[2] += w * acc1
            acc[3] += w * acc2
            acc[nd] += w * Dhat_dot
            tmp[0] = s[0] + cstep * x21
            tmp[1] = s[1] + cstep * x22
            tmp[2] = s[2] + cstep * acc1
            tmp[3] = s[3] + cstep * acc2
            tmp[nd] = s[nd] + cstep * Dhat_dot
        if done:
            return code, k, rows
        # acc is the new state; one pass copies it and checks it (branch-free, so it vectorises):
        # v * 0 is NaN exactly when v is inf or NaN
        bad = 0.0
        over = 0.0
        for i in range(n):
            v = acc[i]
            s[i] = v
            tmp[i] = v
            bad += v * 0.0
            over += 1.0 if abs(v) > threshold else 0.0
        rc = index[k, 2]
        k += 1
        if bad != 0.0 or over > 0.0:
            code = 1
        elif barrier:
            for i in range(2):
                xd = path[rc, i]
                if abs(_xi(s[i] - xd, xd - path[rc, 6 + i], path[rc, 8 + i] - xd)) >= 1.0:
                    code = 2
        rec = (k % log_every == 0) if code == 0 else bad == 0.0
        rec_row = rc
        done = code != 0 or k == n_steps


def trajectory_from_rows(t: np.ndarray, rows: np.ndarray, status: str, t_end: float) -> Trajectory:
    """A Trajectory whose signals are views into ``rows`` (columns SIGNAL_COLUMNS)."""
    signals = {name: rows[:, 2 * i:2 * i + 2] for i, name in enumerate(AXIS_SIGNALS)}
    base = 2 * len(AXIS_SIGNALS)
    signals.update({name: rows[:, base + i] for i, name in enumerate(SCALAR_SIGNALS)})
    return Trajectory(t, signals, status, t_end)


def _tables(loop: ClosedLoop, dt: float, k0: int, k1: int):
    times, index = stage_times(dt, k0, k1)
    return path_table(loop, times), disturbance_table(loop, times), index


def kernel_is_cached() -> bool:
    """Whether numba's on-disk cache holds the kernel's index file.

    False means the next call compiles it (a few seconds, once per install). A kernel that left the disk cache
    (``_recover``) is cached once it is compiled in this process.
    """
    if rk4_chunk.stats.cache_path is None:
        return bool(rk4_chunk.signatures)
    index, _ = cache_file_names(rk4_chunk)
    return os.path.exists(os.path.join(rk4_chunk.stats.cache_path, index))


_recovery_lock = threading.Lock()
_cache_notes: list[str] = []


def cache_warnings() -> list[str]:
    """Notes about a compiled-kernel cache that could not be loaded in this process (for metrics.json)."""
    return list(_cache_notes)


def _kernel_dispatchers() -> list:
    """This module's numba functions cached on disk (those whose statistics name a cache folder)."""
    return [f for f in globals().values() if is_jitted(f) and f.stats.cache_path is not None]


def _remove_cache_files() -> int:
    """Remove the index and data files numba wrote for this module's functions; the number removed.

    Only files named after these functions (``cache_file_names``) in numba's
    cache folder for this module are touched.
    """
    removed = 0
    for dispatcher in _kernel_dispatchers():
        folder = dispatcher.stats.cache_path
        index, data = cache_file_names(dispatcher)
        for name in os.listdir(folder):
            if name == index or data.fullmatch(name):
                os.unlink(os.path.join(folder, name))
                removed += 1
    return removed


def _recover(exc: BaseException, attempt: int) -> None:
    """After a failed cache load: remove heli's kernel cache files (attempt 0), else stop using the disk cache."""
    with _recovery_lock:
        if attempt == 0 and _cache_notes:
            return  # another thread already recovered: retry with its fresh cache
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
        action = "compiling it again without the disk cache"
        if attempt == 0:
            try:
                _remove_cache_files()
                action = "removed its files and compiled it again"
            except OSError:  # a read-only folder, or files of another user
                attempt = 1
        if attempt >= 1:  # each cached function replaced by a copy that has no disk cache (the kernel's calls too)
            for name, value in list(globals().items()):
                if is_jitted(value) and value.stats.cache_path is not None:
                    globals()[name] = uncached_copy(value)
        note = f"compiled-kernel cache could not be loaded ({reason}); {action}"
        _cache_notes.append(note)
        print(f"heli: warning: {note}", file=sys.stderr, flush=True)


def _run_kernel(*args):
    """``rk4_chunk(*args)``; a cache that fails to load is repaired (or bypassed) and the call retried."""
    for attempt in range(3):
        try:
            if not rk4_chunk.signatures:  # its first call: loaded without numba's compiler registries (numba_private)
                load_cached(rk4_chunk, args)
            return rk4_chunk(*args)
        except Exception as exc:
            # a failure before the kernel has a compiled signature is its load (from the disk cache): the kernel's
            # own errors come once it runs, compiled
            if attempt == 2 or rk4_chunk.signatures:
                raise
            _recover(exc, attempt)


def simulate_compiled(loop: ClosedLoop, s0: np.ndarray, settings: SolverSettings, progress=None,
                      chunk_steps: int = DEFAULT_CHUNK_STEPS, shared=None, overlap: bool = True) -> Trajectory:
    """Fixed-step RK4 with the compiled kernel: the Trajectory of ``simulate_rk4``.

    ``shared = (times, index, path, dist)`` for the whole horizon
    (``stage_times(dt, 0, n_steps)``, its ``path_table`` and
    ``disturbance_table`` or None to tabulate this loop's disturbance) is
    computed once and reused by a batch of runs with the same reference and
    envelope (and disturbance). Otherwise the tables
    are made chunk by chunk; with ``overlap`` the next chunk's tables are
    computed on a helper thread while the kernel (which releases the GIL)
    integrates the current one.
    """
    grid = settings.grid()
    log_every, dt = settings.log_every, settings.dt
    n_steps = (grid.size - 1) * log_every
    threshold = settings.divergence_threshold
    reason = stop_reason(loop, 0.0, s0, threshold)
    reducer = reducer_for(loop, dt)
    if reason is not None:
        return _finished(reducer, record(loop, grid[:1], s0[None, :], reason, 0.0))
    p, flags, net = pack_loop(loop, threshold)
    rows = np.empty((grid.size + 1, len(SIGNAL_COLUMNS)))
    s = kernel_state(np.asarray(s0, dtype=float), loop.nodes)
    if shared is not None:
        times, index, path, dist = shared
        if dist is None:
            dist = disturbance_table(loop, times)
        chunk_steps = n_steps  # everything is tabulated already
    else:
        if overlap:
            chunk_steps = min(chunk_steps, max(1, n_steps // 8))
        chunk_steps = max(log_every, (chunk_steps // log_every) * log_every)
    bounds = [(k0, min(k0 + chunk_steps, n_steps)) for k0 in range(0, n_steps, chunk_steps)]
    helper = None
    if shared is None and overlap and len(bounds) > 1:
        from concurrent.futures import ThreadPoolExecutor

        helper = ThreadPoolExecutor(max_workers=1, thread_name_prefix="heli-tables")
    status, t_end, row = "ok", float(grid[-1]), 0
    running = reducer.running()  # carried from chunk to chunk by the kernel
    try:
        upcoming = None if shared is not None else _tables(loop, dt, *bounds[0])
        for c, (k0, k1) in enumerate(bounds):
            if shared is not None:
                pa, dd, ix = path, dist, index[k0:k1]
            else:
                pa, dd, ix = upcoming if not hasattr(upcoming, "result") else upcoming.result()
                if c + 1 < len(bounds):
                    upcoming = (helper.submit(_tables, loop, dt, *bounds[c + 1]) if helper is not None
                                else _tables(loop, dt, *bounds[c + 1]))
            with np.errstate(all="ignore"):
                code, taken, written = _run_kernel(s, k1 - k0, dt, log_every, pa, dd, ix, p, flags, net, rows[row:],
                                                   k0 == 0, running, k0)
            row += written
            if code != 0:
                status, t_end = STATUS_NAMES[code], (k0 + taken) * dt
                break
            if progress is not None:
                progress(k1 * dt)
    finally:
        if helper is not None:
            helper.shutdown(wait=True, cancel_futures=True)
    reducer.load(running)
    t = grid[:row].copy()
    if status != "ok" and row > 0 and np.all(np.isfinite(s)):
        t[-1] = t_end
    return _finished(reducer, trajectory_from_rows(t, rows[:row], status, t_end))


def _finished(reducer, traj: Trajectory) -> Trajectory:
    finish(reducer, traj)
    return traj
