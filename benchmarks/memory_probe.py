"""Where a long sweep's memory goes, in one process (issue 15 item 6).

    python benchmarks/memory_probe.py --jobs 500 [--T 0.05] [--recordings] [--trace 20,250,500] [--depth 8]

Runs ``heli run -m 'controller.rbf.seed=range(0,N)'`` in this process (the CLI's
own code path) and prints, at each phase mark (the up-front check of every job,
job k done, the sweep table), the resident set (``VmRSS``), its peak so far
(``VmHWM``), glibc's heap in use and free (``mallinfo2``: what Python holds
against what the allocator keeps), and Python's traced heap when ``--trace``
names jobs (tracemalloc from the first of them on; the top growth by traceback between the
first and each later traced mark is printed).
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import os
import sys
import tempfile
import time
import tracemalloc


class _Mallinfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in
                ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks",
                 "keepcost")]


_libc = ctypes.CDLL("libc.so.6")
_libc.mallinfo2.restype = _Mallinfo2


def status_mb() -> dict:
    """VmRSS, VmHWM [MB] of this process; glibc's main+thread arenas in use / free [MB] (mallinfo2)."""
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(("VmRSS", "VmHWM", "RssAnon", "RssFile")):
                out[line.split(":")[0]] = int(line.split()[1]) / 1024
            elif line.startswith("Threads"):
                out["threads"] = int(line.split()[1])
    info = _libc.mallinfo2()
    out["malloc_used"] = (info.uordblks + info.hblkhd) / 2**20
    out["malloc_free"] = info.fordblks / 2**20
    out["py_blocks_k"] = sys.getallocatedblocks() / 1000
    return out


def anon_maps_mb() -> dict:
    """Resident anonymous memory [MB] by the size of its mapping (/proc/self/smaps): pymalloc arenas are
    1 MiB maps, glibc's thread arenas 64 MiB (or pieces of them), a native allocator's segments others."""
    out: dict[str, float] = {}
    size = None
    anon = False
    with open("/proc/self/smaps") as f:
        for line in f:
            first = line.split()[0]
            if "-" in first and not first.endswith(":"):
                lo, hi = (int(x, 16) for x in first.split("-"))
                size = hi - lo
                parts = line.split()
                anon = len(parts) < 6 or parts[5] in ("[heap]", "[stack]")
                name = parts[5] if len(parts) >= 6 else ""
            elif first == "Rss:" and anon and size is not None:
                kb = int(line.split()[1])
                mib = size / 2**20
                key = name or ("1MiB" if mib == 1 else "<1MiB" if mib < 1 else "<=8MiB" if mib <= 8.1
                               else "<=64MiB" if mib <= 64 else ">64MiB")
                out[key] = out.get(key, 0.0) + kb / 1024
    return out


def big_anon_maps() -> list[tuple[str, float, float]]:
    """(permissions, size [MiB], resident [MiB]) of every anonymous map over 1 MiB."""
    rows, head = [], None
    with open("/proc/self/smaps") as f:
        for line in f:
            parts = line.split()
            if "-" in parts[0] and not parts[0].endswith(":"):
                lo, hi = (int(x, 16) for x in parts[0].split("-"))
                head = (parts[1], (hi - lo) / 2**20) if len(parts) < 6 else None
            elif parts[0] == "Rss:" and head is not None and head[1] > 1:
                rows.append((*head, int(parts[1]) / 1024))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=500)
    parser.add_argument("--T", type=float, default=0.05)
    parser.add_argument("--recordings", action="store_true")
    parser.add_argument("--trace", default="", help="comma-separated job counts to snapshot the Python heap at")
    parser.add_argument("--depth", type=int, default=8, help="tracemalloc frames per allocation")
    parser.add_argument("--every", type=int, default=0, help="print a mark every this many jobs (0: jobs/10)")
    parser.add_argument("--top", type=int, default=12)
    parser.add_argument("extra", nargs="*", help="more overrides (e.g. hydra.launcher.window=8)")
    parser.add_argument("--dump", action="store_true", help="at the end: the big anonymous maps, then malloc_trim(0)")
    parser.add_argument("--maps", action="store_true", help="also the resident anonymous memory by mapping size")
    a = parser.parse_args()

    import heli_cli.launch.job as job
    import heli_cli.launch.sweep as sweep
    import heli_cli.config.compose as compose
    from heli_cli.cli.app import app

    trace_at = {int(x) for x in a.trace.split(",") if x}
    every = a.every or max(1, a.jobs // 10)
    marks: list[tuple[str, dict]] = []
    snaps: list[tuple[str, object]] = []
    done = [0]
    started = time.perf_counter()

    def mark(name: str, snapshot: bool = False) -> None:
        gc.collect()
        row = status_mb()
        row["t"] = time.perf_counter() - started
        if tracemalloc.is_tracing():
            row["traced"] = tracemalloc.get_traced_memory()[0] / 2**20
            if snapshot:
                snaps.append((name, tracemalloc.take_snapshot()))
        if a.maps:
            row.update({f"anon{k}": v for k, v in anon_maps_mb().items()})
        marks.append((name, row))
        print(f"{name:>14}: " + " ".join(f"{k}={v:.1f}" for k, v in row.items()), file=sys.stderr, flush=True)

    original_execute, original_check, original_table = job.execute, compose.check_overrides, sweep.write_sweep_table \
        if hasattr(sweep, "write_sweep_table") else None

    def execute(*args, **kwargs):
        payload = original_execute(*args, **kwargs)
        done[0] += 1
        k = done[0]
        if trace_at and k == min(trace_at) and not tracemalloc.is_tracing():
            tracemalloc.start(a.depth)  # from the first traced job on: the warm-up (imports, compile) is not traced
        if k in trace_at or k % every == 0 or k == 1:
            mark(f"job {k}", snapshot=k in trace_at)
        return payload

    def check_overrides(*args, **kwargs):
        mark("before check")
        out = original_check(*args, **kwargs)
        mark("after check")
        return out

    import heli_cli.tables.sweep_table as sweep_table
    original_write = sweep_table.write_sweep_table

    def write_sweep_table(*args, **kwargs):
        mark("before table", snapshot=bool(trace_at))
        out = original_write(*args, **kwargs)
        mark("after table", snapshot=bool(trace_at))
        return out

    job.execute = execute
    compose.check_overrides = check_overrides
    import heli_cli.launch.run as run_module
    if hasattr(run_module, "check_overrides"):
        run_module.check_overrides = check_overrides
    sweep_table.write_sweep_table = write_sweep_table
    mark("start")
    with tempfile.TemporaryDirectory(prefix="heli-probe-") as tmp:
        os.chdir(tmp)
        args = ["run", "-m", f"controller.rbf.seed=range(0,{a.jobs})", f"sim.T={a.T}", "output.summary=false",
                f"rerun.enabled={str(a.recordings).lower()}", "hydra.sweep.dir=sweep", *a.extra]
        try:
            app(args)
        except SystemExit as exc:
            print(f"exit {exc.code}", file=sys.stderr)
        mark("end")
        if a.dump:
            for perms, size, rss in sorted(big_anon_maps(), key=lambda r: -r[2]):
                print(f"  map {perms} size {size:7.1f} MiB rss {rss:6.1f} MiB", file=sys.stderr)
            _libc.malloc_trim(0)
            mark("after trim")
    if len(snaps) >= 2:
        base_name, base = snaps[0]
        for name, snap in snaps[1:]:
            stats = snap.compare_to(base, "traceback")
            grown = sum(s.size_diff for s in stats) / 2**20
            print(f"\n=== {name} vs {base_name}: {grown:+.2f} MB traced", file=sys.stderr)
            for s in stats[:a.top]:
                print(f"{s.size_diff / 1024:+9.1f} KiB {s.count_diff:+7d} blocks", file=sys.stderr)
                for line in s.traceback.format()[-2 * min(a.depth, 6):]:
                    print("      " + line, file=sys.stderr)


if __name__ == "__main__":
    main()
