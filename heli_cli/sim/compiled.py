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

numba is imported only here, and this module only when the compiled path runs,
so ``heli --help`` does not pay for it. The first call in a fresh install
compiles the kernel (about 5 s on this machine) and caches it in ``__pycache__``; later
processes load it from disk.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.integrate import SolverSettings, record, stop_reason
from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory

#: Columns of the time-only path table (pairs pitch, yaw); the disturbance d is a table of its own.
PATH_COLUMNS = ("xd", "xd_dot", "xd_ddot", "lower", "upper", "lower_dot", "upper_dot")
#: Columns of the kernel's signal rows: AXIS_SIGNALS as _1, _2 pairs, then SCALAR_SIGNALS.
SIGNAL_COLUMNS = tuple(f"{n}_{i}" for n in AXIS_SIGNALS for i in (1, 2)) + SCALAR_SIGNALS
#: Layout of the float parameter vector of ``pack_loop``.
_PLANT, _NOMINAL = 0, 11
(_C1, _C2, _GAMMA, _GAMMA1, _ETA1, _GAMMA2, _ETA2, _D0, _J, _WIDTH,
 _SAT_LOW, _SAT_HIGH, _THRESHOLD, N_PARAMS) = (22, 24, 26, 28, 29, 30, 31, 32, 33, 34, 35, 37, 39, 40)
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
    """(float parameters, int flags, RBF centres transposed to (10, m)) for the kernel."""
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
    flags = np.array([c.uses_barrier, c.compensates_saturation, loop.saturation is not None], dtype=np.int64)
    return p, flags, np.ascontiguousarray(c.network.centres.T, dtype=float)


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
def _control(s, path, dist, row, p, flags, ct, phi, bits, twok):
    """Controller at state s, path and disturbance row ``row``: (33)/(52) and what (34)-(35) need.

    Fills phi with the RBF activations (31). Returns (z1, z2, alpha, ka, kb, u0,
    u, Dhat') per axis, plus the true plant's x2' of (1)-(4).
    """
    m = ct.shape[1]
    x11, x12, x21, x22 = s[0], s[1], s[2], s[3]
    Dhat = s[4 + 2 * m]
    # scalar reads of the tables, not row views: a view increfs the table, an atomic write that two
    # threads sharing one table would fight over on every stage
    xd1, xd2, xdd1, xdd2, xddd1, xddd2 = (path[row, 0], path[row, 1], path[row, 2], path[row, 3],
                                          path[row, 4], path[row, 5])
    lo1, lo2, up1, up2 = path[row, 6], path[row, 7], path[row, 8], path[row, 9]
    lod1, lod2, upd1, upd2 = path[row, 10], path[row, 11], path[row, 12], path[row, 13]
    z11, z12 = x11 - xd1, x12 - xd2
    ka1, ka2, kb1, kb2 = xd1 - lo1, xd2 - lo2, up1 - xd1, up2 - xd2
    if flags[0]:
        kbar1 = np.sqrt(p[_GAMMA] + ((upd1 - xdd1) / kb1) ** 2 + ((xdd1 - lod1) / ka1) ** 2)
        kbar2 = np.sqrt(p[_GAMMA + 1] + ((upd2 - xdd2) / kb2) ** 2 + ((xdd2 - lod2) / ka2) ** 2)
        a1 = xdd1 - (p[_C1] + kbar1) * z11
        a2 = xdd2 - (p[_C1 + 1] + kbar2) * z12
        h1 = 1.0 if z11 > 0 else 0.0
        h2 = 1.0 if z12 > 0 else 0.0
        cp1 = (h1 / (kb1**2 - z11**2) + (1.0 - h1) / (ka1**2 - z11**2)) * z11
        cp2 = (h2 / (kb2**2 - z12**2) + (1.0 - h2) / (ka2**2 - z12**2)) * z12
    else:
        a1 = xdd1 - p[_C1] * z11
        a2 = xdd2 - p[_C1 + 1] * z12
        cp1, cp2 = z11, z12
    z21, z22 = x21 - a1, x22 - a2
    scale = -1.0 / (2.0 * p[_WIDTH] ** 2)
    z = (x11, x12, x21, x22, xdd1, xdd2, xddd1, xddd2, a1, a2)
    for k in range(m):
        phi[k] = (z[0] - ct[0, k]) ** 2
    for d in range(1, 10):
        zd = z[d]
        for k in range(m):
            phi[k] += (zd - ct[d, k]) ** 2
    for k in range(m):
        phi[k] *= scale
    _exp_nonpositive(phi, bits, twok, m)
    l1 = 0.0
    l2 = 0.0
    for k in range(m):
        l1 += s[4 + 2 * k] * phi[k]
        l2 += s[5 + 2 * k] * phi[k]
    if flags[1]:
        sq1 = np.tanh(z21 / p[_D0])
        sq2 = np.tanh(z22 / p[_D0])
        r1, r2 = Dhat * sq1, Dhat * sq2
        Dhat_dot = p[_GAMMA2] * ((z21 * sq1 + z22 * sq2) - p[_ETA2] * Dhat)
    else:
        r1, r2 = p[_J] * z21, p[_J] * z22
        Dhat_dot = 0.0
    c = np.cos(x11)
    sc = np.sin(x11) * c
    # nominal model (6)-(7) with the controller's parameters
    o = _NOMINAL
    ml2 = p[o + 2] * p[o + 5] ** 2
    jp = p[o] + ml2
    jy = p[o + 1] + ml2 * c**2
    n1 = (-p[o + 2] * p[o + 10] * p[o + 5] * c - p[o + 3] * x21 - ml2 * x22**2 * sc) / jp
    n2 = (-p[o + 4] * x22 + 2.0 * ml2 * x22 * x21 * sc) / jy
    dm1 = n1 + l1 + r1 + cp1 + p[_C2] * z21
    dm2 = n2 + l2 + r2 + cp2 + p[_C2 + 1] * z22
    # u0 = -M^-1 demand, Gaussian elimination with partial pivoting as LAPACK's gesv
    a, b, cc, d = p[o + 6] / jp, p[o + 7] / jp, p[o + 8] / jy, p[o + 9] / jy
    if abs(cc) > abs(a):
        a, b, cc, d = cc, d, a, b
        dm1, dm2 = dm2, dm1
    f = cc / a
    u02 = -((dm2 - f * dm1) / (d - f * b))
    u01 = -((dm1 + b * u02) / a)
    if flags[2]:
        u1 = min(max(u01, p[_SAT_LOW]), p[_SAT_HIGH])
        u2 = min(max(u02, p[_SAT_LOW + 1]), p[_SAT_HIGH + 1])
    else:
        u1, u2 = u01, u02
    # the true plant (1)-(4)
    o = _PLANT
    ml2 = p[o + 2] * p[o + 5] ** 2
    jp = p[o] + ml2
    jy = p[o + 1] + ml2 * c**2
    n1 = (-p[o + 2] * p[o + 10] * p[o + 5] * c - p[o + 3] * x21 - ml2 * x22**2 * sc) / jp
    n2 = (-p[o + 4] * x22 + 2.0 * ml2 * x22 * x21 * sc) / jy
    acc1 = n1 + (p[o + 6] / jp * u1 + p[o + 7] / jp * u2) + dist[row, 0]
    acc2 = n2 + (p[o + 8] / jy * u1 + p[o + 9] / jy * u2) + dist[row, 1]
    return (z11, z12, z21, z22, a1, a2, ka1, ka2, kb1, kb2, u01, u02, u1, u2, Dhat_dot, acc1, acc2)


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _rhs(s, path, dist, row, p, flags, ct, phi, bits, twok, K, j):
    """ds/dt of the closed loop (ClosedLoop.rhs) into K[j]."""
    m = ct.shape[1]
    terms = _control(s, path, dist, row, p, flags, ct, phi, bits, twok)
    z21, z22, Dhat_dot, acc1, acc2 = terms[2], terms[3], terms[14], terms[15], terms[16]
    K[j, 0] = s[2]
    K[j, 1] = s[3]
    K[j, 2] = acc1
    K[j, 3] = acc2
    G1, e1 = p[_GAMMA1], p[_ETA1]
    for k in range(m):
        K[j, 4 + 2 * k] = G1 * (phi[k] * z21 - e1 * s[4 + 2 * k])
        K[j, 5 + 2 * k] = G1 * (phi[k] * z22 - e1 * s[5 + 2 * k])
    K[j, 4 + 2 * m] = Dhat_dot


@njit(cache=True, nogil=True, fastmath=_FM, inline="always")
def _xi(z1, ka, kb):
    """xi of (23)."""
    h = 1.0 if z1 > 0 else 0.0
    return h * z1 / kb + (1.0 - h) * z1 / ka


@njit(cache=True, nogil=True, fastmath=_FM)
def _write_signals(s, path, dist, r, p, flags, ct, phi, bits, twok, sig, row):
    """Row ``row`` of sig (columns SIGNAL_COLUMNS) at state s and table row r (integrate.record)."""
    m = ct.shape[1]
    (z11, z12, z21, z22, a1, a2, ka1, ka2, kb1, kb2, u01, u02, u1, u2, _, _, _) = \
        _control(s, path, dist, r, p, flags, ct, phi, bits, twok)
    pa, dd = path[r], dist[r]
    xi1, xi2 = _xi(z11, ka1, kb1), _xi(z12, ka2, kb2)
    vals = (s[0], s[1], s[2], s[3], pa[0], pa[1], pa[2], pa[3], pa[6], pa[7], pa[8], pa[9],
            ka1, ka2, kb1, kb2, z11, z12, z21, z22, xi1, xi2, a1, a2, u01, u02, u1, u2, dd[0], dd[1])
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
def _stop_code(s, path, r, p, flags):
    """0 to go on, 1 diverged, 2 barrier crossed (integrate.stop_reason)."""
    big = 0.0
    for i in range(s.size):
        v = abs(s[i])
        if not np.isfinite(v):
            return 1
        if v > big:
            big = v
    if big > p[_THRESHOLD]:
        return 1
    if flags[0]:
        for i in range(2):
            xd = path[r, i]
            if abs(_xi(s[i] - xd, xd - path[r, 6 + i], path[r, 8 + i] - xd)) >= 1.0:
                return 2
    return 0


@njit(cache=True, nogil=True, fastmath=_FM)
def rk4_chunk(s, n_steps, dt, log_every, path, dist, index, p, flags, ct, sig, log_first):
    """Advance s in place by up to n_steps RK4 steps on a chunk's tables.

    Step k's stages (times k dt, k dt + dt/2, k dt + dt) read rows
    ``index[k]`` of ``path`` and ``dist``. Writes a row of ``sig`` for the initial state if ``log_first``,
    after every ``log_every``-th step, and for a finite stopping state.
    Returns (status code, steps taken, rows written).
    """
    n = s.size
    m = ct.shape[1]
    phi = np.empty(m)
    bits = np.empty(m, dtype=np.int64)
    twok = bits.view(np.float64)
    K = np.empty((4, n))
    tmp = np.empty(n)
    half = 0.5 * dt
    sixth = dt / 6.0
    rows = 0
    if log_first:
        _write_signals(s, path, dist, index[0, 0], p, flags, ct, phi, bits, twok, sig, 0)
        rows = 1
    for k in range(n_steps):
        # one call site for the four stages keeps the compiled code (and compile time) small
        for j in range(4):
            if j == 0:
                for i in range(n):
                    tmp[i] = s[i]
            else:
                c = dt if j == 3 else half
                for i in range(n):
                    tmp[i] = s[i] + c * K[j - 1, i]
            row = index[k, 0] if j == 0 else (index[k, 2] if j == 3 else index[k, 1])
            _rhs(tmp, path, dist, row, p, flags, ct, phi, bits, twok, K, j)
        for i in range(n):
            s[i] = s[i] + sixth * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])
        rc = index[k, 2]
        code = _stop_code(s, path, rc, p, flags)
        if code != 0:
            finite = True
            for i in range(n):
                finite = finite and np.isfinite(s[i])
            if finite:
                _write_signals(s, path, dist, rc, p, flags, ct, phi, bits, twok, sig, rows)
                rows += 1
            return code, k + 1, rows
        if (k + 1) % log_every == 0:
            _write_signals(s, path, dist, rc, p, flags, ct, phi, bits, twok, sig, rows)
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


def simulate_compiled(loop: ClosedLoop, s0: np.ndarray, settings: SolverSettings, progress=None,
                      chunk_steps: int = DEFAULT_CHUNK_STEPS, shared=None, overlap: bool = True) -> Trajectory:
    """Fixed-step RK4 with the compiled kernel: the Trajectory of ``simulate_rk4``.

    ``shared = (times, index, path)`` for the whole horizon (``stage_times(dt,
    0, n_steps)`` and its ``path_table``) is computed once and reused by a
    batch of runs with the same reference and envelope. Otherwise the tables
    are made chunk by chunk; with ``overlap`` the next chunk's tables are
    computed on a helper thread while the kernel (which releases the GIL)
    integrates the current one.
    """
    grid = settings.grid()
    log_every, dt = settings.log_every, settings.dt
    n_steps = (grid.size - 1) * log_every
    threshold = settings.divergence_threshold
    reason = stop_reason(loop, 0.0, s0, threshold)
    if reason is not None:
        return record(loop, grid[:1], s0[None, :], reason, 0.0)
    p, flags, ct = pack_loop(loop, threshold)
    rows = np.empty((grid.size + 1, len(SIGNAL_COLUMNS)))
    s = np.array(s0, dtype=float)
    if shared is not None:
        times, index, path = shared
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
                code, taken, written = rk4_chunk(s, k1 - k0, dt, log_every, pa, dd, ix, p, flags, ct, rows[row:], k0 == 0)
            row += written
            if code != 0:
                status, t_end = STATUS_NAMES[code], (k0 + taken) * dt
                break
            if progress is not None:
                progress(k1 * dt)
    finally:
        if helper is not None:
            helper.shutdown(wait=True, cancel_futures=True)
    t = grid[:row].copy()
    if status != "ok" and row > 0 and np.all(np.isfinite(s)):
        t[-1] = t_end
    return trajectory_from_rows(t, rows[:row], status, t_end)
