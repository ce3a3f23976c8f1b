"""Compiled fixed-step RK4 for the closed loop (numba, cached on disk).

The same numbers as the numpy reference ``integrate.simulate_rk4``, up to
rounding (tests/test_compiled.py checks every recorded signal to 1e-9):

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
- The RBF activations use ``_exp_nonpositive``, a branch-free exp that the
  compiler vectorises (libm's exp is a call per node and was half the run
  time); its error is within 2 ulp of exp.
- Arithmetic is rearranged where only rounding changes (measured against the
  numpy path: at most ~1e-12 on a 40 s Case 1 run): the weights are held as
  two contiguous columns (``kernel_state``); |Z - c|^2 of (31) is expanded so
  that its time-only part (x_d', x_d'') and kbar of (27) are computed once
  per table row and reused by the stages at that time; the constants of
  (1)-(7) are precomputed and u0 is solved by Cramer's rule; each stage adds
  its rate into the next state directly (no stored stage rates); the stop
  test is one branch-free pass.

numba is imported only here, and this module only when the compiled path runs,
so ``heli --help`` does not pay for it. The first call in a fresh install
compiles the kernel (about 5 s on this machine) and caches it in ``__pycache__``; later
processes load it from disk. A cache that cannot be loaded (garbage or truncated
``.nbi``/``.nbc`` files) is detected by the failing load: heli removes its own
kernel's cache files, recompiles, says so on stderr and keeps the note for the
run's ``warnings`` (``cache_warnings``); if the files cannot be removed it
compiles without the disk cache.
"""

from __future__ import annotations

import os
import re
import sys
import threading

import numpy as np
from numba import njit

from heli_cli.sim.step_metrics import STEP_COLUMNS, finish, reducer_for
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


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _exp_nonpositive(x, bits, twok, m):
    """x[:m] <- exp(x[:m]) for x <= 0 (below -708 gives exp(-708) ~ 3e-308 instead of a subnormal).

    Cody-Waite reduction x = k ln2 + r, |r| <= ln2/2, Taylor polynomial of
    degree 13 (truncation < 5e-18 relative), 2^k built in the exponent bits.
    """
    for k in range(m):
        v = x[k]
        v = v if v > -708.0 else -708.0
        n = np.floor(v * _LOG2E + 0.5)
        r = (v - n * _LN2_HI) - n * _LN2_LO
        q = 1.0 / 6227020800.0
        q = q * r + 1.0 / 479001600.0
        q = q * r + 1.0 / 39916800.0
        q = q * r + 1.0 / 3628800.0
        q = q * r + 1.0 / 362880.0
        q = q * r + 1.0 / 40320.0
        q = q * r + 1.0 / 5040.0
        q = q * r + 1.0 / 720.0
        q = q * r + 1.0 / 120.0
        q = q * r + 1.0 / 24.0
        q = q * r + 1.0 / 6.0
        q = q * r + 0.5
        q = q * r + 1.0
        x[k] = q * r + 1.0
        bits[k] = (np.int64(n) + 1023) << 52
    for k in range(m):
        x[k] = x[k] * twok[k]


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _row_terms(path, row, p, flags, net, cache):
    """The time-only terms of table row ``row`` into cache (once per row, reused by the stages at that time).

    cache[k] = s (|c_k|^2 + |z_t|^2 - 2 z_t . c_t,k) with z_t = (x_d', x_d'')
    and s = -1/(2 b^2): the part of the exponent of (31) that does not depend
    on the state. cache[m] = row, cache[m + 1 : m + 3] = kbar of (27).
    """
    m = net.shape[1]
    scale = p[_SCALE]
    t0, t1, t2, t3 = path[row, 2], path[row, 3], path[row, 4], path[row, 5]
    q = t0 * t0 + t1 * t1 + t2 * t2 + t3 * t3
    for k in range(m):
        cache[k] = scale * (net[10, k] + q - 2.0 * (t0 * net[6, k] + t1 * net[7, k] + t2 * net[8, k] + t3 * net[9, k]))
    cache[m] = row
    if flags[0]:
        for i in range(2):
            xd, xdd = path[row, i], path[row, 2 + i]
            ka, kb = xd - path[row, 6 + i], path[row, 8 + i] - xd
            cache[m + 1 + i] = np.sqrt(p[_GAMMA + i] + ((path[row, 12 + i] - xdd) / kb) ** 2
                                       + ((xdd - path[row, 10 + i]) / ka) ** 2)


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _control(s, path, dist, row, p, flags, net, cache, phi, bits, twok):
    """Controller at state s (kernel order) and table row ``row``: (33)/(52) and what (34)-(35) need.

    Fills phi with the RBF activations (31). Returns (z1, z2, alpha, ka, kb, u0,
    u, Dhat') per axis, plus the true plant's x2' of (1)-(4).
    """
    m = net.shape[1]
    if cache[m] != row:
        _row_terms(path, row, p, flags, net, cache)
    x11, x12, x21, x22 = s[0], s[1], s[2], s[3]
    Dhat = s[4 + 2 * m]
    # scalar reads of the tables, not row views: a view may incref the table, an atomic write to
    # memory all batch threads share (no measurable effect at 2 threads, see benchmarks/RESULTS.md)
    xd1, xd2, xdd1, xdd2 = path[row, 0], path[row, 1], path[row, 2], path[row, 3]
    lo1, lo2, up1, up2 = path[row, 6], path[row, 7], path[row, 8], path[row, 9]
    z11, z12 = x11 - xd1, x12 - xd2
    ka1, ka2, kb1, kb2 = xd1 - lo1, xd2 - lo2, up1 - xd1, up2 - xd2
    if flags[0]:
        a1 = xdd1 - (p[_C1] + cache[m + 1]) * z11
        a2 = xdd2 - (p[_C1 + 1] + cache[m + 2]) * z12
        # (29): select the active side (as barrier.coupling_gain); the other one may be 0/0
        cp1 = z11 / ((kb1 * kb1 if z11 > 0 else ka1 * ka1) - z11 * z11)
        cp2 = z12 / ((kb2 * kb2 if z12 > 0 else ka2 * ka2) - z12 * z12)
    else:
        a1 = xdd1 - p[_C1] * z11
        a2 = xdd2 - p[_C1 + 1] * z12
        cp1, cp2 = z11, z12
    z21, z22 = x21 - a1, x22 - a2
    # |Z - c_k|^2 = |c_k|^2 + |z_t|^2 - 2 z_t.c_t + |z_s|^2 - 2 z_s.c_s: the time-only part comes from
    # the row cache, so a stage costs 6 multiply-adds per node instead of 10 differences and squares
    scale = p[_SCALE]
    base = scale * (x11 * x11 + x12 * x12 + x21 * x21 + x22 * x22 + a1 * a1 + a2 * a2)
    w0, w1, w2, w3, w4, w5 = (-2.0 * scale * x11, -2.0 * scale * x12, -2.0 * scale * x21,
                              -2.0 * scale * x22, -2.0 * scale * a1, -2.0 * scale * a2)
    for k in range(m):
        phi[k] = (cache[k] + base) + (w0 * net[0, k] + w1 * net[1, k] + w2 * net[2, k]
                                      + w3 * net[3, k] + w4 * net[4, k] + w5 * net[5, k])
    _exp_nonpositive(phi, bits, twok, m)
    l1 = 0.0
    l2 = 0.0
    for k in range(m):
        l1 += s[4 + k] * phi[k]
        l2 += s[4 + m + k] * phi[k]
    if flags[1]:
        sq1 = np.tanh(z21 * p[_INV_D0])
        sq2 = np.tanh(z22 * p[_INV_D0])
        r1, r2 = Dhat * sq1, Dhat * sq2
        Dhat_dot = p[_GAMMA2] * ((z21 * sq1 + z22 * sq2) - p[_ETA2] * Dhat)
    else:
        r1, r2 = p[_J] * z21, p[_J] * z22
        Dhat_dot = 0.0
    c = np.cos(x11)
    sc = np.sin(x11) * c
    # nominal model (6)-(7) with the controller's parameters
    o, q = _NOMINAL, _NOMINAL_K
    ml2 = p[q]
    inv_jy = 1.0 / (p[q + 6] + ml2 * c * c)
    n1 = (-p[q + 2] * c - p[o + 3] * x21 - ml2 * x22 * x22 * sc) * p[q + 1]
    n2 = (-p[o + 4] * x22 + p[q + 5] * x22 * x21 * sc) * inv_jy
    dm1 = n1 + l1 + r1 + cp1 + p[_C2] * z21
    dm2 = n2 + l2 + r2 + cp2 + p[_C2 + 1] * z22
    # u0 = -M^-1 demand by Cramer's rule: M is 2 x 2 and far from singular (det M ~ 1 (rad/s^2/V)^2
    # in Table 1, bounded by plant.input_matrix_determinant_bound), so one reciprocal is enough
    a, b, cc, d = p[q + 3], p[q + 4], p[o + 8] * inv_jy, p[o + 9] * inv_jy
    inv_det = 1.0 / (a * d - b * cc)
    u01 = -(d * dm1 - b * dm2) * inv_det
    u02 = -(a * dm2 - cc * dm1) * inv_det
    if flags[2]:
        u1 = min(max(u01, p[_SAT_LOW]), p[_SAT_HIGH])
        u2 = min(max(u02, p[_SAT_LOW + 1]), p[_SAT_HIGH + 1])
    else:
        u1, u2 = u01, u02
    # the true plant (1)-(4)
    o, q = _PLANT, _PLANT_K
    ml2 = p[q]
    inv_jy = 1.0 / (p[q + 6] + ml2 * c * c)
    n1 = (-p[q + 2] * c - p[o + 3] * x21 - ml2 * x22 * x22 * sc) * p[q + 1]
    n2 = (-p[o + 4] * x22 + p[q + 5] * x22 * x21 * sc) * inv_jy
    acc1 = n1 + (p[q + 3] * u1 + p[q + 4] * u2) + dist[row, 0]
    acc2 = n2 + (p[o + 8] * inv_jy * u1 + p[o + 9] * inv_jy * u2) + dist[row, 1]
    return (z11, z12, z21, z22, a1, a2, ka1, ka2, kb1, kb2, u01, u02, u1, u2, Dhat_dot, acc1, acc2)


# not inlined into the four stage calls: inlining it there made the first (compiling) run
# 14 s instead of 9 s for an 8 % faster kernel (62 vs 67 ms per 40 s run)
@njit(cache=True, nogil=True, fastmath=_FM)
def _stage(s, tmp, acc, w, c, path, dist, row, p, flags, net, cache, phi, bits, twok):
    """One RK4 stage: f = ds/dt at tmp (ClosedLoop.rhs, kernel order); acc += w f, tmp <- s + c f.

    Fused so that a stage makes one pass over the state and no stage rates are stored.
    Returns u0 at tmp (the step sample of sim/step_metrics.py takes the first stage's).
    """
    m = net.shape[1]
    terms = _control(tmp, path, dist, row, p, flags, net, cache, phi, bits, twok)
    z21, z22 = terms[2], terms[3]
    f0, f1, f2, f3, fD = tmp[2], tmp[3], terms[15], terms[16], terms[14]
    acc[0] += w * f0
    acc[1] += w * f1
    acc[2] += w * f2
    acc[3] += w * f3
    acc[4 + 2 * m] += w * fD
    tmp[0] = s[0] + c * f0
    tmp[1] = s[1] + c * f1
    tmp[2] = s[2] + c * f2
    tmp[3] = s[3] + c * f3
    tmp[4 + 2 * m] = s[4 + 2 * m] + c * fD
    G1, e1 = p[_GAMMA1], p[_ETA1]
    for k in range(m):
        f = G1 * (phi[k] * z21 - e1 * tmp[4 + k])
        acc[4 + k] += w * f
        tmp[4 + k] = s[4 + k] + c * f
    for k in range(m):
        f = G1 * (phi[k] * z22 - e1 * tmp[4 + m + k])
        acc[4 + m + k] += w * f
        tmp[4 + m + k] = s[4 + m + k] + c * f
    return terms[10], terms[11]


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _xi(z1, ka, kb):
    """xi of (23), the active side selected (as barrier.normalised_error)."""
    return z1 / kb if z1 > 0 else z1 / ka


@njit(cache=True, nogil=True, fastmath=_FM)
def _write_signals(s, path, dist, r, p, flags, net, cache, phi, bits, twok, sig, row):
    """Row ``row`` of sig (columns SIGNAL_COLUMNS) at state s and table row r (integrate.record)."""
    m = net.shape[1]
    (z11, z12, z21, z22, a1, a2, ka1, ka2, kb1, kb2, u01, u02, u1, u2, _, _, _) = \
        _control(s, path, dist, r, p, flags, net, cache, phi, bits, twok)
    xi1, xi2 = _xi(z11, ka1, kb1), _xi(z12, ka2, kb2)
    vals = (s[0], s[1], s[2], s[3], path[r, 0], path[r, 1], path[r, 2], path[r, 3], path[r, 6], path[r, 7],
            path[r, 8], path[r, 9], ka1, ka2, kb1, kb2, z11, z12, z21, z22, xi1, xi2, a1, a2, u01, u02, u1, u2,
            dist[r, 0], dist[r, 1])
    for i in range(30):
        sig[row, i] = vals[i]
    w = 0.0
    for k in range(2 * m):
        w += s[4 + k] ** 2
    sig[row, 30] = np.sqrt(w)
    sig[row, 31] = s[4 + 2 * m]
    if flags[0]:
        v1 = 0.5 * np.log(1.0 / (1.0 - xi1**2)) + 0.5 * np.log(1.0 / (1.0 - xi2**2))
    else:
        v1 = 0.5 * (z11**2 + z12**2)
    sig[row, 32] = v1 + 0.5 * (z21**2 + z22**2)


@njit(cache=True, nogil=True, fastmath=_FM)
def _barrier_crossed(s, path, r):
    """|xi| >= 1 on an axis at state s and table row r (integrate.stop_reason, barrier part)."""
    for i in range(2):
        xd = path[r, i]
        if abs(_xi(s[i] - xd, xd - path[r, 6 + i], path[r, 8 + i] - xd)) >= 1.0:
            return True
    return False


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _step_sample(s, path, r, u01, u02, steps, k):
    """Row k of steps (step_metrics.STEP_COLUMNS) at state s (a step's start) and table row r."""
    for i in range(2):
        xd, lo, up = path[r, i], path[r, 6 + i], path[r, 8 + i]
        steps[k, i] = s[i] - lo
        steps[k, 2 + i] = up - s[i]
        steps[k, 4 + i] = _xi(s[i] - xd, xd - lo, up - xd)
    steps[k, 6] = u01
    steps[k, 7] = u02


@njit(cache=True, nogil=True, fastmath=_FM)
def rk4_chunk(s, n_steps, dt, log_every, path, dist, index, p, flags, net, sig, log_first, steps):
    """Advance s (kernel order, see kernel_state) in place by up to n_steps RK4 steps on a chunk's tables.

    Step k's stages (times k dt, k dt + dt/2, k dt + dt) read rows
    ``index[k]`` of ``path`` and ``dist``. Writes a row of ``sig`` for the initial state if ``log_first``,
    after every ``log_every``-th step, and for a finite stopping state. Writes row k of ``steps``
    (step_metrics.STEP_COLUMNS) for the state at the start of step k.
    Returns (status code, steps taken, rows written).
    """
    n = s.size
    m = net.shape[1]
    phi = np.empty(m)
    bits = np.empty(m, dtype=np.int64)
    twok = bits.view(np.float64)
    cache = np.empty(m + 3)
    cache[m] = -1.0  # no row yet
    tmp = s.copy()
    acc = s.copy()
    threshold = p[_THRESHOLD]
    rows = 0
    if log_first:
        _write_signals(s, path, dist, index[0, 0], p, flags, net, cache, phi, bits, twok, sig, 0)
        rows = 1
    for k in range(n_steps):
        # one call site for the four stages keeps the compiled code (and compile time) small
        for j in range(4):
            w = dt / 6.0 if j == 0 or j == 3 else dt / 3.0
            c = 0.5 * dt if j < 2 else dt
            row = index[k, 0] if j == 0 else (index[k, 2] if j == 3 else index[k, 1])
            ua, ub = _stage(s, tmp, acc, w, c, path, dist, row, p, flags, net, cache, phi, bits, twok)
            if j == 0:
                _step_sample(s, path, row, ua, ub, steps, k)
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
        code = 1 if (bad != 0.0 or over > 0.0) else (2 if flags[0] and _barrier_crossed(s, path, rc) else 0)
        if code != 0:
            if bad == 0.0:
                _write_signals(s, path, dist, rc, p, flags, net, cache, phi, bits, twok, sig, rows)
                rows += 1
            return code, k + 1, rows
        if (k + 1) % log_every == 0:
            _write_signals(s, path, dist, rc, p, flags, net, cache, phi, bits, twok, sig, rows)
            rows += 1
    return 0, n_steps, rows


def trajectory_from_rows(t: np.ndarray, rows: np.ndarray, status: str, t_end: float) -> Trajectory:
    """A Trajectory whose signals are views into ``rows`` (columns SIGNAL_COLUMNS)."""
    signals = {name: rows[:, 2 * i:2 * i + 2] for i, name in enumerate(AXIS_SIGNALS)}
    base = 2 * len(AXIS_SIGNALS)
    signals.update({name: rows[:, base + i] for i, name in enumerate(SCALAR_SIGNALS)})
    return Trajectory(t, signals, status, t_end)


def _tables(loop: ClosedLoop, dt: float, k0: int, k1: int):
    times, index = stage_times(dt, k0, k1)
    return path_table(loop, times), disturbance_table(loop, times), index


def kernel_is_cached() -> bool | None:
    """Whether numba's on-disk cache holds the kernel (None if numba's layout is unknown).

    False means the next call compiles it (about 10 s, once per install).
    """
    try:
        return os.path.exists(rk4_chunk._cache._cache_file._index_path)
    except AttributeError:  # numba internals moved; then we cannot tell
        return None


_recovery_lock = threading.Lock()
_cache_notes: list[str] = []


def cache_warnings() -> list[str]:
    """Notes about a compiled-kernel cache that could not be loaded in this process (for metrics.json)."""
    return list(_cache_notes)


def _is_cache_failure(exc: BaseException) -> bool:
    """Whether the exception was raised while numba read its on-disk cache (not by the kernel itself)."""
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename.replace(os.sep, "/").endswith("numba/core/caching.py"):
            return True
        tb = tb.tb_next
    return False


def _kernel_dispatchers() -> list:
    """This module's cached numba functions."""
    return [f for f in globals().values() if getattr(getattr(f, "_cache", None), "_cache_file", None) is not None]


def _remove_cache_files() -> int:
    """Remove the index and data files numba wrote for this module's functions; the number removed.

    Only files named after these functions (``compiled.<name>-<line>.pyXY.nbi`` and
    ``....<k>.nbc``) in numba's cache folder for this module are touched.
    """
    removed = 0
    for dispatcher in _kernel_dispatchers():
        cache_file = dispatcher._cache._cache_file
        folder, index = cache_file._cache_path, cache_file._index_name
        data = re.compile(re.escape(index[:-len(".nbi")]) + r"\.\d+\.nbc")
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
            except (OSError, AttributeError):  # read-only folder, or numba internals moved
                attempt = 1
        if attempt >= 1:
            for dispatcher in _kernel_dispatchers():
                dispatcher._cache.disable()
        note = f"compiled-kernel cache could not be loaded ({reason}); {action}"
        _cache_notes.append(note)
        print(f"heli: warning: {note}", file=sys.stderr, flush=True)


def _run_kernel(*args):
    """``rk4_chunk(*args)``; a cache that fails to load is repaired (or bypassed) and the call retried."""
    for attempt in range(3):
        try:
            return rk4_chunk(*args)
        except Exception as exc:
            if attempt == 2 or not _is_cache_failure(exc):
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
    reductions = []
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
            steps = np.empty((k1 - k0, len(STEP_COLUMNS)))
            with np.errstate(all="ignore"):
                code, taken, written = _run_kernel(s, k1 - k0, dt, log_every, pa, dd, ix, p, flags, net, rows[row:], k0 == 0, steps)
            step_t = np.arange(k0, k0 + taken, dtype=float) * dt
            if helper is not None:  # reduced on the helper thread (in chunk order) while the kernel runs on
                reductions.append(helper.submit(reducer.add, step_t, steps[:taken]))
            else:
                reducer.add(step_t, steps[:taken])
            row += written
            if code != 0:
                status, t_end = STATUS_NAMES[code], (k0 + taken) * dt
                break
            if progress is not None:
                progress(k1 * dt)
        for done in reductions:
            done.result()
    finally:
        if helper is not None:
            helper.shutdown(wait=True, cancel_futures=True)
    t = grid[:row].copy()
    if status != "ok" and row > 0 and np.all(np.isfinite(s)):
        t[-1] = t_end
    return _finished(reducer, trajectory_from_rows(t, rows[:row], status, t_end))


def _finished(reducer, traj: Trajectory) -> Trajectory:
    finish(reducer, traj)
    return traj
