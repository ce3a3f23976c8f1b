"""Run a group of sweep jobs on the batched path: the work of heli's ``hydra/launcher=batched``.

``run_jobs`` takes what a Hydra launcher gets (the sweep's config, the jobs'
override lists, the first job's number) and returns Hydra's ``JobReturn`` list,
so the local launcher plugin (``hydra_plugins/heli_plugins``) and a
Slurm task that runs several jobs can both call it. For each job, in order:

1. its Hydra config (``SweepComposer.hydra_config``: Hydra's ``load_sweep_config``,
   composed once per set of group choices, each job given its own copy), its job
   config (as plain containers, ``config.plain.PlainJobs``, where that is exact;
   else composed) and its run plan (``build_plan``, from the experiment and study
   that ``heli run``'s check built from the same job config where it kept them:
   ``launch.checked_sweep.CheckedPlan``);
2. if the compiled kernel can take the plan (``kernel_takes_plan``), its
   simulation and metrics up to ``2 * window`` jobs ahead: in the sweep's worker
   processes (``launch.workers``, forked by ``heli run -m``; the first jobs'
   simulations started by its check, ``launch.checked_sweep``), else on a pool of
   threads, one per core (the kernel releases the GIL);
3. Hydra's ``run_job`` sequence (``_run_job``) with heli's task, which finds the
   plan and waits for its simulation (``launch.job.PlannedJob``, bound to the task) and writes the folder as for any
   launcher: the ``.hydra/`` snapshot here, then recording, time series and
   ``metrics.json`` last on one writer thread (``_Writer``, a few jobs behind), then
   the job's line on the terminal, which says what its ``metrics.json`` says.

Folders are written in job order. Everything else (a plan
that does not build, a Monte Carlo study, solve_ivp, the numpy backend, a
baseline controller, a digital loop, a simulation that raised in the batch)
takes the task's usual path in the same sweep, so its status and error are what
any launcher records. Memory is bounded by ``window`` jobs, not by the sweep.
A signal stops the batch: the files already queued for the writer are written,
the job that was starting or running records ``interrupted``, and jobs simulated
but not begun have no folder (not done; ``heli run --resume`` runs them).
"""

from __future__ import annotations

import functools
import logging
import os
import queue
import sys
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from heli_cli.launch.recordings import SWEEP_RECORDINGS_MAX
from heli_cli.sinks.run_folder import METRICS, RECORDING, read_timeseries

log = logging.getLogger(__name__)

#: Longest wait for one batched simulation [s] before the job falls back to the task's own path.
RESULT_TIMEOUT_S = 3600.0
#: How often a wait wakes up to look for a stopped batch [s].
POLL_S = 0.5


#: A sweep of at most this many jobs with recordings writes ``comparison.rrd`` itself (from its results,
#: kept decimated while it runs); a longer one leaves it to ``heli view SWEEP`` (on request), as it leaves
#: its jobs' recordings (``launch.recordings``): memory then stays flat in the sweep's length, and more
#: lines than this are not readable in one panel anyway.
COMPARISON_MAX_RUNS = SWEEP_RECORDINGS_MAX
#: The signals of a comparison (``sinks.rerun_compare``: runs' x1, z1, u0, u; the first run's xd and bounds).
COMPARISON_SIGNALS = ("x1", "z1", "u0", "u", "xd", "lower", "upper")


#: ``hydra.sweep.subdir`` in ``conf/config.yaml``: the job folder's name, ``<num>_<slug of the override dirname>``.
JOB_SUBDIR = "${hydra.job.num}_${heli_slug:${hydra.job.override_dirname}}"


def kernel_takes_plan(plan) -> bool:
    """A single run on the compiled RK4 kernel (what ``sim.simulate.simulate`` would send there)."""
    return plan is not None and kernel_takes_experiment(plan.experiment, plan.study)


def kernel_takes_experiment(experiment, study) -> bool:
    """``kernel_takes_plan`` of a plan with this experiment and Monte Carlo study (None: a single run)."""
    from heli_cli.sim.simulate import runs_on_kernel

    return study is None and runs_on_kernel(experiment.loop, experiment.solver)


@dataclass
class _Job:
    num: int
    overrides: list[str]
    config: object  #: the sweep config (with ``hydra``) as the basic launcher hands it to ``run_job``, or None:
    #: the composer's Hydra config of the job (``SweepComposer.hydra_config``), set again when the job runs
    task_cfg: object  #: the job config without ``hydra``: what the task gets (a ``PlainNode`` when its plan
    #: is built: then the task reads only its ``output.summary``, and the plan's hash on a resume)
    run_dir: str
    text: object = None  #: the job config's texts (``config.yaml_text.ConfigText``): the snapshot, the hash
    plan: object = None
    future: object = None  #: the batched simulation, or None: the task simulates


class _Batcher:
    """Simulates jobs in the sweep's worker processes (``launch.workers``) or on ``threads`` threads, the next
    ``window`` ahead of the one being written.

    On threads each job runs ``launch.job.simulate_plan`` (the task's own simulation, so the
    same result and the same test hooks); the compiled kernel releases the GIL, so
    the threads use every core while this thread writes folders. A simulation that
    raised leaves its job without a result: the task simulates it again and records
    the error as any launcher does.
    """

    def __init__(self, threads: int | None, workers=None):
        from concurrent.futures import ThreadPoolExecutor

        from heli_cli.sim.batch import default_threads

        self.workers = workers  #: ``launch.workers.SimWorkers``: simulate there instead (threads=None only)
        self.sent: list = []  #: the futures given to the workers, cancelled at ``close`` if not begun
        self.workers_lost = False  #: the workers' pool broke: jobs are simulated by the task
        self.pool = None if workers is not None else ThreadPoolExecutor(
            max_workers=default_threads() if threads is None else max(1, int(threads)), thread_name_prefix="heli-batched")

    def submit(self, job: _Job) -> None:
        from heli_cli.launch import job as job_module

        if self.workers is not None:
            try:
                job.future = self.workers.submit(job.plan.experiment)
            except Exception as exc:  # noqa: BLE001  a worker died (BrokenProcessPool): the task simulates it here
                if not self.workers_lost:
                    log.warning("a simulation worker process ended (%s); the sweep's jobs run in this process", exc)
                self.workers_lost = True
                return
            self.sent = [f for f in self.sent if not f.done()] + [job.future]
        else:
            job.future = self.pool.submit(job_module.simulate_plan, job.plan)

    def result(self, job: _Job, tick=None):
        """The job's (trajectory, metrics), or None (not batched, raised, or not done within RESULT_TIMEOUT_S).
        ``tick``: called before each short wait (the job's heartbeat), or None."""
        from concurrent.futures import TimeoutError as FutureTimeout

        if job.future is None:
            return None
        waited = 0.0
        while waited < RESULT_TIMEOUT_S:  # short waits: a signal reaches this thread between them
            if tick is not None:
                tick()
            try:
                return job.future.result(timeout=POLL_S)
            except FutureTimeout:
                waited += POLL_S
            except Exception:  # noqa: BLE001  the task simulates it again and records the error
                log.debug("batched simulation raised; the task runs it again", exc_info=True)
                return None
        job.future.cancel()
        return None

    def close(self) -> None:
        """Cancel what has not started; a simulation in progress finishes on its own (one run each)."""
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)
        for future in self.sent:
            future.cancel()


class _Awaited:
    """A job's batched simulation, awaited by its task once the job's folder exists (``launch.job.execute``, which
    beats the job's heartbeat meanwhile: a running job of the batched launcher says so in its ``status.json``).
    ``result``: what the wait gave, for the sweep's overlay."""

    def __init__(self, batcher: _Batcher, job: _Job):
        self.batcher, self.job, self.result = batcher, job, None

    def __call__(self, tick=None):
        self.result = self.batcher.result(self.job, tick)
        self.job.future = None
        return self.result


class _Writer:
    """One background thread that writes the files of simulated jobs (recording, time series, metrics.json
    last), in job order, while this thread prepares and snapshots the next ones.

    At most ``depth`` jobs wait (``defer`` blocks, in bounded steps, when the queue
    is full). ``close`` writes what is queued (bounded by ``timeout``): a job whose
    files were not all written has no metrics.json, so it is not done.
    """

    def __init__(self, depth: int = 4):
        self.queue: queue.Queue = queue.Queue(maxsize=max(1, depth))
        self.thread = threading.Thread(target=self._loop, name="heli-writer", daemon=True)
        self.thread.start()

    def defer(self, write) -> None:
        waited = 0.0
        while self.thread.is_alive():
            try:
                self.queue.put(write, timeout=POLL_S)
                return
            except queue.Full:
                waited += POLL_S
                if waited >= RESULT_TIMEOUT_S:
                    break
        write()  # the writer is gone or stuck: write here

    def _loop(self) -> None:
        while True:
            write = self.queue.get()
            if write is None:
                return
            try:
                write()  # launch.job._finish: never raises
            except Exception:  # noqa: BLE001
                log.exception("writing a job's files failed")

    def close(self, timeout: float = 120.0) -> None:
        try:
            self.queue.put(None, timeout=timeout)
        except queue.Full:
            return
        self.thread.join(timeout)


def _run_dir(config) -> str:
    """The job folder Hydra's ``run_job`` will make (``hydra.sweep.dir`` / ``hydra.sweep.subdir``)."""
    from omegaconf import OmegaConf

    from heli_cli.overrides import slug

    sweep = OmegaConf.to_container(config.hydra.sweep, resolve=False)
    if "${hydra:" in str(sweep):  # e.g. from a --config-dir
        _set_hydra_config(config)
    if sweep.get("subdir") == JOB_SUBDIR and "${" not in str(sweep.get("dir")):  # heli's own: its value without resolving
        job = config.hydra.job
        return os.path.abspath(os.path.join(sweep["dir"], f"{job.num}_{slug(job.override_dirname)}"))

    return os.path.abspath(os.path.join(str(OmegaConf.select(config, "hydra.sweep.dir")),
                                        str(OmegaConf.select(config, "hydra.sweep.subdir"))))


def _set_hydra_config(config) -> None:
    """``HydraConfig.instance().set_config(config)``; a config that is the Hydra config alone (``{"hydra": node}``,
    read-only: ``SweepComposer.hydra_config``) is set as it is, without ``set_config``'s masked deep copy."""
    from hydra.core.hydra_config import HydraConfig

    if len(config) == 1 and "hydra" in config:
        HydraConfig.instance().cfg = config
    else:
        HydraConfig.instance().set_config(config)


def _set_output_dir(runtime, output_dir: str) -> None:
    """``runtime.output_dir = output_dir`` in this job's own Hydra config (``hydra.runtime``), as Hydra's ``run_job``
    sets it; directly where the node is writable, so that no context's exit walks a node that a signal left half
    written (the job ends with it, and no other job holds it)."""
    from omegaconf import OmegaConf, read_write

    if OmegaConf.is_readonly(runtime):
        with read_write(runtime):
            runtime.output_dir = output_dir
    else:
        runtime.output_dir = output_dir


def _run_job(hydra_context, task_function, config, task_cfg, text=None, output_dir: str | None = None,
             hydra_yaml=None) -> object:
    """``hydra.core.utils.run_job`` for one sweep job, without its deep copies of the config.

    Hydra's ``run_job`` deep-copies the job's config (the task's copy, without the
    ``hydra`` node), and ``HydraConfig.set_config`` the Hydra config (to keep in the
    JobReturn): a large share of a batched job's cost. Here the task's copy is ``task_cfg``,
    made by ``SweepComposer`` with the config, and ``config`` can be the Hydra config
    alone (``SweepComposer.hydra_config``: ``{"hydra": node}``, what ``set_config``
    would make of the sweep config), set as it is. The rest is Hydra's sequence: the
    folder, the ``.hydra/`` snapshot (the same nodes, dumped by ``config.yaml_text``
    from ``text``, the job config's ``ConfigText``: the same bytes), the Hydra config
    set once (heli's sweep folders are plain paths, so the folder needs no Hydra config
    to resolve), the job's logging and environment, the callbacks (given ``config``),
    the working directory. The JobReturn holds the Hydra config itself
    (``ReleaseJobConfigs`` drops both configs at the job's end).
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import JobReturn, JobRuntime, JobStatus, configure_log, env_override
    from omegaconf import OmegaConf

    from heli_cli.config.yaml_text import ConfigText, to_yaml
    from heli_cli.sinks.run_folder import write_snapshot

    callbacks = hydra_context.callbacks
    old_cwd = os.getcwd()
    orig_hydra_cfg = HydraConfig.instance().cfg
    if output_dir is None:  # Hydra sets the Hydra config first, needed only by a ${hydra:...} in the folder
        output_dir = _run_dir(config)
    if OmegaConf.select(config, "hydra.runtime.output_dir", throw_on_missing=False) != output_dir:
        _set_output_dir(config.hydra.runtime, output_dir)
    _set_hydra_config(config)
    text = ConfigText(task_cfg) if text is None else text
    chdir = False
    try:
        ret = JobReturn()
        ret.cfg = task_cfg
        hydra_cfg = HydraConfig.instance().cfg
        ret.hydra_cfg = hydra_cfg
        ret.overrides = OmegaConf.to_container(config.hydra.overrides.task)
        Path(output_dir).mkdir(parents=True, exist_ok=True)
        chdir = bool(config.hydra.job.chdir)  # version_base 1.3: None means False
        if chdir:
            os.chdir(output_dir)
            ret.working_dir = output_dir
        else:
            ret.working_dir = old_cwd
        configure_log(config.hydra.job_logging, config.hydra.verbose)
        if config.hydra.output_subdir is not None:
            # SweepComposer.hydra_yaml: the text of to_yaml(hydra_cfg), most of it dumped once
            write_snapshot(output_dir, text.as_written(), hydra_yaml(hydra_cfg) if hydra_yaml is not None else
                           to_yaml(hydra_cfg), to_yaml(config.hydra.overrides.task))
        with env_override(hydra_cfg.hydra.job.env_set):
            callbacks.on_job_start(config=config, task_function=task_function)
            try:
                ret.return_value = task_function(task_cfg)
                ret.status = JobStatus.COMPLETED
            except Exception as exc:
                ret.return_value = exc
                ret.status = JobStatus.FAILED
        ret.task_name = JobRuntime.instance().get("name")
        for handler in (*logging.getLogger().handlers, *logging.getLogger("hydra").handlers):  # the job's log, written
            try:
                handler.flush()
            except Exception:  # a handler that cannot flush (a closed stream) keeps the job's result, as in Hydra
                pass
        callbacks.on_job_end(config=config, job_return=ret)
        return ret
    finally:
        HydraConfig.instance().cfg = orig_hydra_cfg
        if chdir:
            os.chdir(old_cwd)


def _run_interruptible(hydra_context, task, job_hydra, job: _Job, hydra_yaml):
    """``_run_job`` of ``job``; a signal that stops it between its folder and its end leaves ``metrics.json``
    with status ``interrupted`` there (``launch.job.mark_interrupted``: only in a folder that has its snapshot
    and no metrics.json yet), so the stop is recorded, not a folder holding only ``.hydra/``. A folder this
    call made that is still empty is removed: the job did not begin, as one not reached."""
    from heli_cli.launch.job import mark_interrupted

    run_dir = Path(job.run_dir)
    existed = run_dir.is_dir()  # a resumed job's folder, or one made by Hydra before
    try:
        return _run_job(hydra_context, task, job_hydra, job.task_cfg, job.text, job.run_dir, hydra_yaml)
    except KeyboardInterrupt:
        try:
            if not existed and run_dir.is_dir() and not any(run_dir.iterdir()):
                run_dir.rmdir()
            else:
                mark_interrupted(run_dir)
        except OSError:  # e.g. a full disk: the sweep still ends interrupted, and the job has no record
            pass
        raise


def _status(returned) -> str | None:
    """A finished job's status, from what its task returned: the status dict, or the objective's value handed to
    a search sweeper (``task.ObjectiveValue``, a float that carries the status); None if it tells none."""
    if isinstance(returned, dict):
        return returned.get("status")
    return getattr(returned, "status", None)


class _Comparison:
    """The sweep's ``comparison.rrd``, made from its jobs' results as they are written (``COMPARISON_MAX_RUNS``)."""

    def __init__(self, target: Path | None, jobs: int):
        self.target = target if jobs <= COMPARISON_MAX_RUNS else None
        self.runs: list = []

    def add(self, job: _Job, result, ret) -> None:
        """Keep the job's overlay series: from the batch, or read back from its Parquet (the task's path)."""
        from heli_cli.overrides import label
        from heli_cli.sim.trajectory import STATUSES, Trajectory
        from heli_cli.sinks.rerun_sink import decimate

        plan = job.plan
        folder = Path(job.run_dir)
        if self.target is None or plan is None or plan.output.recording is None:
            return
        status = _status(ret.return_value)
        if status not in STATUSES:
            return
        traj = result[0] if result is not None else None
        if traj is None:  # written by the task already
            if not (folder / RECORDING).is_file():
                return
            try:
                traj = Trajectory.from_pandas(read_timeseries(folder))
            except Exception:  # noqa: BLE001  no time series (output.timeseries=false): not in the overlay
                return
        traj = decimate(traj, plan.output.recording.max_points)
        kept = Trajectory(traj.t.copy(), {k: traj[k].copy() for k in COMPARISON_SIGNALS}, status, traj.t_end, traj.message)
        self.runs.append((label(job.overrides), kept))

    def write(self) -> None:
        """Write it (two runs or more, and no such file yet: heli replaces no file it did not make)."""
        if self.target is None or len(self.runs) < 2 or self.target.exists():
            return
        from heli_cli.sinks.rerun_compare import write_comparison

        try:
            write_comparison(self.target, self.runs)
        except Exception as exc:  # noqa: BLE001  a view of the sweep, not a result: heli view can make it again
            print(f"heli: warning: {self.target.name} not written: {type(exc).__name__}: {exc}", file=sys.stderr)
        finally:
            self.runs = []


def _already_done(job_config, run_dir: str) -> bool:
    """A resumed sweep's finished job: the task skips it, so it is not simulated again."""
    from heli_cli.environment import RESUME_ENV

    if os.environ.get(RESUME_ENV) != "1" or not (Path(run_dir) / METRICS).exists():
        return False
    from heli_cli.launch.job import finished

    return finished(job_config, Path(run_dir)) is not None


def run_jobs(hydra_context, task_function, config, job_overrides: Sequence[Sequence[str]], initial_job_idx: int,
             window: int = 8, threads: int | None = None, composer=None, comparison: Path | None = None,
             checked=None) -> list:
    """Run these jobs of the sweep ``config`` in order, simulating kernel jobs in batches; Hydra's JobReturns.

    ``window``: jobs prepared and simulated ahead of the one being written (memory
    grows with it, not with the sweep); ``threads``: cores for the batch (None:
    every core this process may use); ``composer``: a ``SweepComposer`` of this
    sweep to reuse (the sweeper's: its configs are composed already);
    ``comparison``: where to write the overlay of these jobs' recordings when all
    of them ran (``COMPARISON_MAX_RUNS``), or None; ``checked``: what ``heli run``'s check
    built and started (``launch.checked_sweep.CheckedSweep``): a job takes its experiment,
    study and simulation when its config is the one the check built them from.
    """
    from hydra.core.utils import configure_log
    from omegaconf import open_dict

    from heli_cli.config.sweep_compose import SweepComposer
    from heli_cli.config.plain import PlainNode
    from heli_cli.config.plan import build_plan
    from heli_cli.config.yaml_text import ConfigText
    from heli_cli.launch.job import PlannedJob, git_state_once

    composer = composer if composer is not None else SweepComposer(hydra_context.config_loader, config)
    window = max(1, int(window))
    workers = checked.workers if checked is not None and threads is None else None
    batcher, writer = _Batcher(threads, workers), _Writer()
    overlay = _Comparison(comparison, len(job_overrides))
    pending: list[_Job] = []  # prepared, not yet written, in job order
    runs: list = []
    next_job = 0

    def prepare(k: int) -> _Job:
        num = initial_job_idx + k
        overrides = list(job_overrides[k])
        run_dir = composer.job_dir(overrides, num, JOB_SUBDIR)  # heli's own folder names: no Hydra config to set up
        if run_dir is None:
            hydra_cfg = composer.hydra_config(overrides, num)
            run_dir = _run_dir(hydra_cfg) if hydra_cfg is not None else None
        check_keys = composer.must_check_keys(overrides)  # the schema-key walk reads the DictConfig
        plain = composer.plain_job(overrides) if run_dir is not None and not check_keys else None
        if plain is not None:  # the job config read from plain containers: the task reads nothing else of it
            job = _Job(num, overrides, None, PlainNode(plain), run_dir)
        elif run_dir is not None:
            job = _Job(num, overrides, None, composer.job_config(overrides), run_dir)
        else:
            full, job_config = composer.sweep_config(overrides)
            with open_dict(full):
                full.hydra.job.id = num
                full.hydra.job.num = num
            job = _Job(num, overrides, full, job_config, _run_dir(full))
        job.text = ConfigText(job.task_cfg, fragments=composer.fragments(overrides) if plain is not None else None)
        if composer.reads_hydra(overrides):  # its values depend on the Hydra config of its own run: the task builds it
            return job
        built = None  # what the check built from this same job config (the first job of a set of choices is composed)
        if checked is not None and checked.has(overrides):
            built = checked.take(overrides, plain if plain is not None else composer.plain_job(overrides))
        try:
            job.plan = build_plan(job.task_cfg, check_keys=check_keys, text=job.text,
                                  built=built.built if built is not None else None)
        except Exception:  # noqa: BLE001  the task builds it again and records the error as the job's status
            job.plan = None
            if plain is not None:  # from Hydra's own config, as any launcher would
                job.task_cfg = composer.job_config(overrides)
                job.text = ConfigText(job.task_cfg)
        else:
            if check_keys:
                composer.keys_are_known(overrides)
        started = built.future if built is not None else None
        if kernel_takes_plan(job.plan) and not _already_done(job.task_cfg, job.run_dir):
            if started is not None:
                job.future = started
            else:
                batcher.submit(job)
        elif started is not None:
            started.cancel()
        return job

    def fill() -> None:
        nonlocal next_job
        while next_job < len(job_overrides) and len(pending) < 2 * window:
            pending.append(prepare(next_job))
            next_job += 1

    try:
        with git_state_once():  # one reading of the git state for these jobs' provenance
            fill()
            while pending:
                job = pending.pop(0)
                if len(pending) < window:  # the next ones simulate while this one is written
                    fill()
                awaited = _Awaited(batcher, job) if job.future is not None else None
                task = task_function if job.plan is None else functools.partial(
                    task_function, planned=PlannedJob(job.plan, awaited, writer.defer))
                log.info(f"\t#{job.num} : {' '.join(job.overrides)}")
                job_hydra = job.config if job.config is not None else composer.hydra_config(job.overrides, job.num,
                                                                                             job.run_dir)
                hydra_yaml = composer.hydra_yaml(job.overrides) if job.config is None else None
                ret = _run_interruptible(hydra_context, task, job_hydra, job, hydra_yaml)
                result = awaited.result if awaited is not None else None
                job.config = job.task_cfg = job.text = job_hydra = job.future = awaited = None
                try:
                    overlay.add(job, result, ret)
                except Exception:  # noqa: BLE001  the overlay is a view: heli view makes it from the Parquet files
                    log.debug("comparison overlay: job left out", exc_info=True)
                del result
                runs.append(ret)
                configure_log(config.hydra.hydra_logging, config.hydra.verbose)
            writer.close()
            overlay.write()
    finally:
        writer.close()  # what is queued is simulated: written, a few jobs at most
        batcher.close()
    return runs
