"""The names of the files heli writes into a job folder, for the readers that clean or export them.

One place for ``heli clean`` and ``heli export``: a file not named here is not
heli's, so clean never removes it. (Other modules still spell some of these
names themselves; they agree with this list.)
"""

from __future__ import annotations

#: Written last; its presence marks a finished job.
METRICS = "metrics.json"
#: The Rerun recording (a view of the run; ``rerun.enabled``).
RECORDING = "recording.rrd"
#: Every recorded signal on the output grid (``output.timeseries``); a Monte Carlo study's worst scenario.
TIMESERIES = ("timeseries.parquet", "mc_worst_timeseries.parquet")
#: A Monte Carlo study's per-scenario metrics and its summary.
STUDY = ("mc_metrics.parquet", "mc_summary.json")
#: Hydra's job log, written only under ``hydra/job_logging=default`` (``hydra.job.name`` is ``heli``).
JOB_LOG = "heli.log"
#: Hydra's snapshot folder and the files in it.
SNAPSHOT_DIR = ".hydra"
SNAPSHOT = ("config.yaml", "hydra.yaml", "overrides.yaml")
#: Figures ``heli plot`` writes into a run folder (``figure2.png``, ...), by suffix, and the folder some write into.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
FIGURE_DIR = "figures"

#: Folders of a sweep where a study writes its tables and figures.
STUDY_DIRS = ("tables", FIGURE_DIR)

#: Every file heli (or Hydra for it) writes directly in a job folder.
JOB_FILES = (METRICS, RECORDING, *TIMESERIES, *STUDY, JOB_LOG)
