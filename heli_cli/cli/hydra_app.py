"""The ``@hydra.main`` entry that ``heli run`` hands its arguments to.

Running through Hydra itself keeps ``-m`` (multirun), sweeper and launcher
plugins, ``--cfg job`` and the ``.hydra/`` snapshot working.
"""

from __future__ import annotations

import re
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

from heli_cli.config.schema import register

register()

#: Payloads of the jobs run in this process (basic launcher), for the CLI's exit code.
RESULTS: list[dict] = []


def slug(text: str, limit: int = 80) -> str:
    """A path-safe, readable folder name from an override string."""
    safe = re.sub(r"[^A-Za-z0-9._=,+-]+", "-", text.replace("/", "-").replace("'", "").replace('"', ""))
    safe = safe.strip("-.") or "default"
    return safe[:limit]


if not OmegaConf.has_resolver("heli_slug"):
    OmegaConf.register_new_resolver("heli_slug", slug)


@hydra.main(version_base="1.3", config_path="pkg://heli_cli.conf", config_name="config")
def hydra_task(cfg) -> None:
    from heli_cli.job import execute
    from heli_cli.sinks.terminal import print_summary, progress_bar

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    overrides = list(hc.overrides.task)
    with progress_bar(float(cfg.sim.T), "simulating") as progress:
        payload = execute(cfg, run_dir, overrides, progress)
    payload["run_dir"] = str(run_dir)
    RESULTS.append(payload)
    if cfg.output.summary:
        _report(payload, overrides, run_dir, print_summary)


def _report(payload: dict, overrides: list[str], run_dir: Path, print_summary) -> None:
    from rich.console import Console

    console = Console()
    if payload["status"] == "error":
        Console(stderr=True).print(f"[red]error[/red] in run {run_dir}: {payload['error']}", markup=True, highlight=False)
        return
    shown = [o.replace('"', "").replace("'", "") for o in overrides]
    title = "heli run " + " ".join(shown) if shown else "heli run (defaults)"
    if "mc" in payload:
        from heli_cli.sinks.mc_report import print_study

        print_study(payload["mc"], title, str(run_dir), console)
        return
    print_summary(payload["metrics"], title, str(run_dir), console)
