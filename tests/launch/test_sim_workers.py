"""A sweep's simulations in a process pool started at ``heli run -m``'s start (``launch/workers.py``), and what
its check hands the launch (``launch/checked_sweep.py``).

The workers are forked only where no other thread runs, which a test process that
imported numpy never is: each worker check runs in a fresh Python process that
starts them before it imports numpy (``in_fresh_python``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from concurrent.futures import Future
from pathlib import Path

import pytest

from heli_cli.launch.checked_sweep import CheckedSweep
from heli_cli.launch.run import may_batch

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers are forked on Linux only")

TESTS = Path(__file__).parents[1]

#: Three jobs of a small sweep, as override lists (the fresh interpreters build their plans).
JOBS = [["controller.c1=[10,15]", "controller.rbf.seed=0", "sim.T=2"],
        ["controller.c1=[8,12]", "controller.rbf.seed=1", "sim.T=2"],
        ["controller=no_blf", "controller.rbf.seed=2", "sim.T=2"]]

#: Defined in every fresh interpreter: whether a child of it is still there (not reaped).
CHILDREN_LEFT = """
def children_left():
    try:
        os.waitpid(-1, os.WNOHANG)
        return True
    except ChildProcessError:
        return False
"""


def in_fresh_python(tmp_path: Path, body: str, timeout: float = 240) -> dict:
    """Run ``body`` (which sets ``out``, a dict) in a new interpreter in ``tmp_path`` with ``JOBS`` defined; return
    ``out``. ``children_left()`` tells whether a child of it was left unreaped."""
    script = (f"import json, os, sys\nsys.path.insert(0, {str(TESTS)!r})\nout = {{}}\n{CHILDREN_LEFT}"
              f"JOBS = {JOBS!r}\n{textwrap.dedent(body)}\nprint(json.dumps(out))\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def assert_same_as_without_workers(sweep: list[str], with_workers: Path, in_tmp: Path, jobs: int, keys) -> None:
    """The sweep run again in this process (which has threads: no workers) gives ``jobs`` folders, each ok and
    equal in ``keys`` of its metrics.json to the folder the workers' sweep wrote."""
    from in_process import heli_main

    here = heli_main("run", *sweep, "hydra.sweep.dir=threads", cwd=in_tmp)
    assert here.returncode == 0, here.stderr
    folders = sorted(p.name for p in with_workers.iterdir() if p.is_dir())
    assert len(folders) == jobs and folders == sorted(p.name for p in (in_tmp / "threads").iterdir() if p.is_dir())
    for name in folders:
        a = json.loads((with_workers / name / "metrics.json").read_text())
        b = json.loads((in_tmp / "threads" / name / "metrics.json").read_text())
        assert a["status"] == "ok" and all(a[k] == b[k] for k in keys), name


#: The fresh interpreter's check that a worker's result is this process's, bit for bit.
SAME_RESULT = """
def same(a, b):
    import numpy as np
    (ta, ma), (tb, mb) = a, b
    return (ta.status == tb.status and list(ta.signals) == list(tb.signals) and np.array_equal(ta.t, tb.t)
            and all(np.array_equal(ta[k], tb[k], equal_nan=True) for k in ta.signals) and json.dumps(ma) == json.dumps(mb))

def plans():
    from heli_cli.config.compose import compose_config
    from heli_cli.config.plan import build_plan
    return [build_plan(compose_config(*job)) for job in JOBS]
"""


@linux_only
def test_workers_simulate_what_this_process_would_bit_for_bit(tmp_path):
    out = in_fresh_python(tmp_path, """
        from heli_cli.launch.workers import SimWorkers
        with SimWorkers.start(2) as workers:  # before numpy is imported, as in heli run -m
            out["forked"] = workers is not None and len(workers.processes)
            """ + textwrap.indent(SAME_RESULT, " " * 12) + """
            experiments = [p.experiment for p in plans()]
            futures = [workers.submit(e) for e in experiments]
            there = [f.result(timeout=120) for f in futures]
            out["kernel_imported_here"] = "heli_cli.sim.compiled" in sys.modules
            out["same"] = [same(r, e.run()) for r, e in zip(there, experiments)]
        out["children_left"] = children_left()
    """)
    assert out == {"forked": 2, "kernel_imported_here": False, "same": [True, True, True], "children_left": False}


@linux_only
def test_a_finished_jobs_result_is_freed_with_its_future_without_a_collection(tmp_path):
    """A sweep's memory stays flat in its length: a job's future, once dropped, takes its trajectory along
    at once (no reference cycle that only the cyclic collector would break)."""
    out = in_fresh_python(tmp_path, """
        import gc
        import weakref
        from heli_cli.launch.workers import SimWorkers
        with SimWorkers.start(1) as workers:
            from heli_cli.config.compose import compose_config
            from heli_cli.config.plan import build_plan
            gc.disable()
            future = workers.submit(build_plan(compose_config(*JOBS[0])).experiment)
            out["status"] = future.result(timeout=120)[0].status
            gone = weakref.ref(future)
            del future
            out["freed"] = gone() is None
    """)
    assert out == {"status": "ok", "freed": True}


@linux_only
def test_an_error_in_a_worker_is_raised_here_as_it_would_be_in_this_process(tmp_path):
    out = in_fresh_python(tmp_path, """
        class Broken:  # defined before the fork: the worker unpickles it by name
            def run(self):
                raise ValueError("planned failure (test)")

        from heli_cli.launch.workers import SimWorkers
        with SimWorkers.start(1) as workers:
            for where, call in (("worker", lambda: workers.submit(Broken()).result(timeout=60)), ("here", Broken().run)):
                try:
                    call()
                except Exception as exc:
                    out[where] = f"{type(exc).__name__}: {exc}"
            out["still_serving"] = workers.submit(Broken.__new__(Broken)).exception(timeout=60) is not None
            out["children"] = len(workers.processes)
    """)
    assert out == {"worker": "ValueError: planned failure (test)", "here": "ValueError: planned failure (test)",
                   "still_serving": True, "children": 1}


@linux_only
def test_the_workers_are_a_standard_library_process_pool_forked_at_once(tmp_path):
    out = in_fresh_python(tmp_path, """
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        from heli_cli.launch.workers import SimWorkers
        with SimWorkers.start(2) as workers:  # every worker forked here, before numpy or any thread of the pool
            out["pool"] = isinstance(workers.pool, ProcessPoolExecutor)
            out["workers"] = sorted(p.pid for p in workers.processes) == sorted(
                p.pid for p in multiprocessing.active_children()) and len(workers.processes)
        out["children_left"] = children_left()
    """)
    assert out == {"pool": True, "workers": 2, "children_left": False}


@linux_only
def test_a_killed_worker_breaks_the_pool_and_no_later_job_is_sent_to_it(tmp_path):
    out = in_fresh_python(tmp_path, """
        import signal
        from heli_cli.launch.workers import SimWorkers
        with SimWorkers.start(1) as workers:
            """ + textwrap.indent(SAME_RESULT, " " * 12) + """
            experiments = [p.experiment for p in plans()]
            workers.submit(experiments[0]).result(timeout=120)  # the worker is up and has loaded the kernel
            os.kill(workers.processes[0].pid, signal.SIGKILL)
            out["after"] = type(workers.submit(experiments[1]).exception(timeout=60)).__name__
            try:
                workers.submit(experiments[2])
                out["later"] = "accepted"
            except RuntimeError as exc:
                out["later"] = type(exc).__name__
        out["children_left"] = children_left()
    """)
    assert out == {"after": "BrokenProcessPool", "later": "BrokenProcessPool", "children_left": False}


@linux_only
def test_a_sweep_whose_workers_die_simulates_its_jobs_here_with_the_same_numbers(tmp_path, in_tmp):
    sweep = ["-m", "controller.c1=[10,15],[8,12]", "controller.rbf.seed=0,1,2", "sim.T=1", "output.summary=false",
             "rerun.enabled=false"]
    out = in_fresh_python(tmp_path, f"""
        from heli_cli.launch import workers
        real = workers.simulate_packed

        def dies_at_its_second_job(experiment, calls=[]):  # each worker has its own list (forked)
            calls.append(experiment)
            if len(calls) == 2:
                os._exit(1)
            return real(experiment)

        workers.simulate_packed = dies_at_its_second_job
        from heli_cli.cli.app import main
        sys.argv = ["heli", "run", *{sweep!r}, "hydra.sweep.dir=sweep"]
        try:
            main()
        except SystemExit as exc:
            out["code"] = exc.code
        out["kernel_imported_here"] = "heli_cli.sim.compiled" in sys.modules  # the jobs after the crash ran here
        out["children_left"] = children_left()
    """)
    assert out == {"code": 0, "kernel_imported_here": True, "children_left": False}
    assert_same_as_without_workers(sweep, tmp_path / "sweep", in_tmp, 6, ("status", "metrics"))


@linux_only
def test_closing_the_workers_ends_a_simulation_in_progress_at_once_and_reaps_them(tmp_path):
    out = in_fresh_python(tmp_path, """
        import time
        from heli_cli.launch.workers import SimWorkers
        workers = SimWorkers.start(1)  # before numpy is imported (compose_config imports it)
        from heli_cli.config.compose import compose_config
        from heli_cli.config.plan import build_plan
        warm = build_plan(compose_config("sim.T=0.1")).experiment
        workers.submit(warm).result(timeout=120)
        long = build_plan(compose_config("sim.T=2000")).experiment  # ~5 s of simulation
        def cpu_ticks(pid):
            return sum(int(x) for x in open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[11:13])

        pid = workers.processes[0].pid
        ticks = cpu_ticks(pid)
        future = workers.submit(long)
        deadline = time.monotonic() + 60
        while cpu_ticks(pid) < ticks + 10 and time.monotonic() < deadline:  # the child is simulating (0.1 CPU-s)
            time.sleep(0.01)
        out["simulating"] = cpu_ticks(pid) >= ticks + 10
        started = time.monotonic()
        workers.close()
        out["error"] = type(future.exception(timeout=30)).__name__
        out["waited_s"] = time.monotonic() - started
        try:
            workers.submit(warm)
            out["later"] = "accepted"
        except RuntimeError:  # the pool is shut down: no call is made after close
            out["later"] = "refused"
        out["children_left"] = children_left()
    """)
    assert out["simulating"] and out["error"] == "BrokenProcessPool" and out["waited_s"] < 2.0 and not out["children_left"]
    assert out["later"] == "refused"


@linux_only
def test_heli_run_m_simulates_in_its_workers_the_same_numbers_and_leaves_no_process(tmp_path, in_tmp):
    sweep = ["-m", "controller.c1=[10,15],[8,12]", "controller.rbf.seed=0,1", "sim.T=2", "output.summary=false",
             "rerun.enabled=false"]
    out = in_fresh_python(tmp_path, f"""
        from heli_cli.cli.app import main
        sys.argv = ["heli", "run", *{sweep!r}, "hydra.sweep.dir=sweep"]
        try:
            main()
        except SystemExit as exc:
            out["code"] = exc.code
        out["kernel_imported_here"] = "heli_cli.sim.compiled" in sys.modules  # the children simulated every job
        out["children_left"] = children_left()
    """)
    assert out == {"code": 0, "kernel_imported_here": False, "children_left": False}
    assert_same_as_without_workers(sweep, tmp_path / "sweep", in_tmp, 4, ("status", "metrics", "provenance"))


@linux_only
def test_ahead_simulations_with_the_launchers_own_threads_leave_every_job_recorded(tmp_path):
    """``hydra.launcher.threads`` puts the launcher's simulations on threads while the check's first 16 ran in the
    workers: those jobs were written while the threads still imported the kernel, and reading its cache notes
    from the half-imported module raised outside the job's ``try`` (jobs 8-15 were left without metrics.json)."""
    out = in_fresh_python(tmp_path, """
        from heli_cli.cli.app import main
        sys.argv = ["heli", "run", "-m", "controller.rbf.seed=range(0,24)", "sim.T=1", "output.summary=false",
                    "rerun.enabled=false", "hydra.launcher.threads=2", "hydra.sweep.dir=sweep"]
        try:
            main()
        except SystemExit as exc:
            out["code"] = exc.code
    """)
    statuses = [json.loads(p.read_text())["status"] for p in sorted((tmp_path / "sweep").glob("*/metrics.json"))]
    assert out == {"code": 0} and statuses == ["ok"] * 24


@pytest.mark.parametrize("args, batched", [
    (["-m", "a=1,2"], True),
    (["-m", "hydra/launcher=batched", "a=1,2"], True),
    (["-m", "hydra/launcher=basic", "a=1,2"], False),
    (["-m", "hydra/launcher=local_parallel"], False),
    (["-m", "--cfg", "job"], False),
])
def test_workers_are_forked_unless_the_command_line_chooses_another_launcher(args, batched):
    assert may_batch(args) is batched


class _Job:
    def __init__(self, overrides, plain, launcher="hydra_plugins.heli_plugins.batched_launcher.BatchedLauncher"):
        self.overrides, self.plain, self.launcher = overrides, plain, launcher
        self.experiment, self.study = _KernelExperiment(), None


class _KernelExperiment:
    """What ``kernel_takes_experiment`` reads of an experiment: a compiled controller on the numba RK4, no digital loop."""

    class loop:  # noqa: N801
        digital = None

        class controller:  # noqa: N801
            compiled = True

    class solver:  # noqa: N801
        method, backend = "rk4", "numba"


class _Workers:
    def __init__(self):
        self.sent = []

    def submit(self, experiment):
        future = Future()
        self.sent.append(future)
        return future


def test_a_job_gets_the_simulation_started_for_its_own_config_only():
    workers = _Workers()
    ahead = CheckedSweep(workers, jobs=2)
    ahead.checked(_Job(["a=1"], {"a": 1}))
    ahead.checked(_Job(["a=2"], {"a": 2}))
    ahead.checked(_Job(["a=3"], {"a": 3}))  # beyond the first two: checked, not simulated
    assert len(workers.sent) == 2 and all(ahead.was_checked([f"a={k}"]) for k in (1, 2, 3))
    assert not ahead.was_checked(["a=4"])
    assert ahead.take(["a=1"], {"a": 1}).future is workers.sent[0]
    assert ahead.take(["a=1"], {"a": 1}) is None  # taken once
    assert ahead.take(["a=2"], {"a": 2.5}) is None and workers.sent[1].cancelled()  # another config: not its result
    assert ahead.take(["a=3"], {"a": 3}).future is None  # its plan kept, no simulation


def test_nothing_is_simulated_ahead_without_workers_on_another_launcher_or_on_a_resume():
    workers = _Workers()
    CheckedSweep(None).checked(_Job(["a=1"], {"a": 1}))
    CheckedSweep(workers, simulate=False).checked(_Job(["a=1"], {"a": 1}))
    CheckedSweep(workers).checked(_Job(["a=1"], {"a": 1}, launcher="hydra._internal.core_plugins.basic_launcher.BasicLauncher"))
    CheckedSweep(workers).checked(_Job(["a=1"], None))  # only composing gives its config: nothing to compare a result with
    assert workers.sent == []


def test_what_no_job_takes_is_cancelled_at_close():
    workers = _Workers()
    ahead = CheckedSweep(workers)
    ahead.checked(_Job(["a=1"], {"a": 1}))
    ahead.close()
    assert workers.sent[0].cancelled() and not ahead.has(["a=1"])


def test_the_sweeper_composes_no_job_that_heli_run_checked(in_tmp, monkeypatch):
    from heli_cli.config.sweep_compose import SweepComposer
    from in_process import heli_main

    validated = []
    real = SweepComposer.validate
    monkeypatch.setattr(SweepComposer, "validate", lambda self, overrides: (validated.append(overrides),
                                                                            real(self, overrides))[1])
    done = heli_main("run", "-m", "controller.rbf.seed=0,1,2", "sim.T=0.05", "output.summary=false",
                     "rerun.enabled=false", "hydra.sweep.dir=sw", cwd=in_tmp)
    assert done.returncode == 0, done.stderr
    assert validated == [] and len([p for p in (in_tmp / "sw").iterdir() if (p / "metrics.json").is_file()]) == 3

    from heli_cli.launch.task import launch  # Hydra launched without heli run's check: the sweeper checks every job
    launch(["-m", "controller.rbf.seed=3,4", "sim.T=0.05", "output.summary=false", "rerun.enabled=false",
            "hydra.sweep.dir=sw2"])
    assert sorted(o[0] for o in validated) == ["controller.rbf.seed=3", "controller.rbf.seed=4"]


def test_the_task_reaches_another_process_as_run_job_without_what_the_check_started():
    import pickle

    import cloudpickle

    from heli_cli.launch.task import run_job

    task = CheckedSweep(_Workers())
    assert pickle.loads(pickle.dumps(task)) is run_job and cloudpickle.loads(cloudpickle.dumps(task)) is run_job


def test_a_packed_trajectory_comes_back_with_the_same_signals_bit_for_bit():
    import pickle

    import numpy as np

    from heli_cli.launch.workers import pack, unpack
    from heli_cli.sim.trajectory import Trajectory

    rng = np.random.default_rng(7)
    rows = rng.normal(size=(9, 7))
    traj = Trajectory(np.arange(9) * 0.1, {"x1": rows[:, 0:2], "V2": rows[:, 2], "x1_meas": rows[:, 3:5],
                                           "W_norm": rows[:, 6]}, "diverged", 0.75, "state not finite",
                      {"step_metrics": None})
    back = unpack(pickle.loads(pickle.dumps(pack(traj))))  # as it crosses the pipe
    assert list(back.signals) == list(traj.signals) and np.array_equal(back.t, traj.t)
    assert all(np.array_equal(back[k], traj[k]) and back[k].shape == traj[k].shape for k in traj.signals)
    assert (back.status, back.t_end, back.message, back.info) == (traj.status, traj.t_end, traj.message, traj.info)



def test_every_column_of_a_packed_trajectorys_time_series_is_contiguous_and_equal():
    """What the job's ``timeseries.parquet`` is made of needs no gathering copy (``Trajectory.to_arrow``)."""
    import pickle

    import numpy as np

    from heli_cli.launch.workers import pack, unpack
    from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory

    rows = np.random.default_rng(3).normal(size=(11, 2 * len(AXIS_SIGNALS) + len(SCALAR_SIGNALS)))
    signals = {name: rows[:, 2 * i:2 * i + 2] for i, name in enumerate(AXIS_SIGNALS)}  # strided, as the kernel's
    signals.update({name: rows[:, 2 * len(AXIS_SIGNALS) + i] for i, name in enumerate(SCALAR_SIGNALS)})
    traj = Trajectory(np.arange(11) * 0.01, signals, "ok", 0.1)
    back = unpack(pickle.loads(pickle.dumps(pack(traj))))
    assert all(column.flags.c_contiguous for column in back.columns().values())
    assert not all(column.flags.c_contiguous for column in traj.columns().values())
    assert back.to_arrow().equals(traj.to_arrow())


#: Hand-made process plumbing the standard library's pools replace: forks, pipes, import blockers, the collector off.
PLUMBING = {("os", "fork"), ("os", "forkpty"), ("os", "pipe"), ("sys", "meta_path"), ("gc", "disable"), ("gc", "freeze")}
#: The kept shortcuts, each in its own module for its measured speed (benchmarks/bench_run_tricks.py).
KEPT = {"sinks/no_pandas.py": {"sys.meta_path"}}


def test_heli_starts_its_processes_through_the_standard_library_only():
    import ast

    package = Path(__file__).parents[2] / "heli_cli"
    found = []
    for path in sorted(package.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and (node.value.id, node.attr) in PLUMBING
                    and f"{node.value.id}.{node.attr}" not in KEPT.get(path.relative_to(package).as_posix(), ())):
                found.append(f"{path.relative_to(package)}:{node.lineno}: {node.value.id}.{node.attr}")
    assert found == []


@linux_only
def test_closed_workers_leave_no_thread_so_the_next_sweep_in_this_process_gets_workers_again(tmp_path):
    """``close`` waits (bounded) for the pool's manager thread: the next ``start`` in the same process finds one
    thread again and forks its workers (two sweeps from one Python session, a notebook, both get workers)."""
    out = in_fresh_python(tmp_path, """
        import threading
        import time
        from heli_cli.launch.workers import SimWorkers
        before = set(threading.enumerate())
        pools = []
        for _ in range(2):
            workers = SimWorkers.start(1)
            pools.append(workers is not None)
            if workers is not None:
                out.setdefault("pids", []).append(workers.pool.submit(os.getpid).result(timeout=60))
                busy = workers.pool.submit(time.sleep, 60)  # closed mid-job, as a sweep stopped by Ctrl-C
                queued = [workers.pool.submit(time.sleep, 60) for _ in range(3)]
                while not busy.running():
                    time.sleep(0.01)
                workers.close()
        out["pools"] = pools
        out["threads_left"] = [t.name for t in threading.enumerate() if t not in before]
        out["children_left"] = children_left()
    """)
    assert out["pools"] == [True, True] and out["threads_left"] == [] and not out["children_left"]
    assert len(set(out["pids"])) == 2 and os.getpid() not in out["pids"]
