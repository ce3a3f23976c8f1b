"""The Python heap a sweep keeps from job to job, by tracemalloc, for the sweep-memory tests."""

import gc
import tracemalloc


def sweep_heap_per_job(monkeypatch, start_at: int, args: list[str]) -> tuple[int, dict[int, int]]:
    """Run the sweep ``heli run ARGS`` in this process; return its exit code and, per finished job (from 1),
    the bytes tracemalloc holds after a full collection (tracing from job ``start_at`` on, 0 before it)."""
    import heli_cli.launch.job as job
    from heli_cli.launch.sweep import call_hydra

    traced = {}
    original = job.execute

    def execute(*a, **kwargs):
        payload = original(*a, **kwargs)
        gc.collect()  # garbage in reference cycles is not kept memory
        done = len(traced) + 1
        if done == start_at:
            tracemalloc.start(1)
        traced[done] = tracemalloc.get_traced_memory()[0] if tracemalloc.is_tracing() else 0
        return payload

    monkeypatch.setattr(job, "execute", execute)
    try:
        code = call_hydra(args)
    finally:
        tracemalloc.stop()
    return code, traced
