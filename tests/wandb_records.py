"""Offline wandb runs read back with wandb's own reader (``wandb leet inspect --json``), as a user would open them."""
import json
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class OfflineRun:
    """One ``run-<id>.wandb`` file: its run record (``display_name``, ``group``, ``job_type``, ``tags``, ...), the
    config and summary with every update applied, the history rows in order, and the run's ``files/`` folder."""

    path: Path
    run: dict
    config: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    history: list[dict] = field(default_factory=list)

    @property
    def files(self) -> Path:
        return self.path.parent / "files"

    def rows_with(self, key: str) -> list[dict]:
        return [row for row in self.history if key in row]

    def media(self, value: dict) -> list[Path]:
        """The files of a logged media value: one file, a list of videos or a list of images."""
        if "videos" in value:
            names = [video["path"] for video in value["videos"]]
        else:
            names = value.get("filenames") or [value["path"]]
        return [self.files / name for name in names]


def offline_runs(folder: Path) -> list[OfflineRun]:
    """Every offline run under ``folder``, in the order they were started."""
    runs = [read_run(path) for path in folder.glob("**/offline-run-*/run-*.wandb")]
    return sorted(runs, key=lambda run: run.run["start_time"])  # folder names have whole seconds only


def read_run(path: Path) -> OfflineRun:
    records = subprocess.run([sys.executable, "-m", "wandb", "leet", "inspect", "--json", str(path)], check=True,
                             capture_output=True, text=True, env={**os.environ, "WANDB_SILENT": "true"}).stdout
    run = None
    for line in records.splitlines():
        record = json.loads(line)
        kind, body = record["type"], record.get(record["type"], {})
        if kind == "run":
            run = OfflineRun(path, body)
            run.config.update(body.get("config", {}).get("update", {}))
        elif kind == "config":
            run.config.update(body.get("update", {}))
        elif kind == "summary":
            run.summary.update(_nested(body.get("update", {})))
        elif kind == "history":
            run.history.append(_nested(body["item"]))
    assert run is not None, f"{path}: no run record"
    return run


def _nested(item: dict) -> dict:
    """The reader writes a logged dict flat (``"val/clip._type"``); nest it again (``{"val/clip": {"_type"}}``)."""
    nested = {}
    for key, value in item.items():
        name, dot, field = key.partition(".")
        if dot:
            nested.setdefault(name, {})[field] = value
        else:
            nested[name] = value
    return nested
