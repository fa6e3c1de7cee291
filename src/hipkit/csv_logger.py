"""``AppendingCSVLogger``: Lightning's CSVLogger, except that it appends to an earlier ``metrics.csv``.

Lightning's CSV writer deletes ``metrics.csv`` whenever its folder is not empty, so a resumed run (``hipkit fit``
after a kill, a stage resuming from ``last.ckpt``) or a later ``hipkit test`` in a run folder would lose every
metric logged before. This writer keeps the file, takes its columns into the header and appends. Rows logged after
the last checkpoint by a killed run stay: the resumed run logs those steps again below them (the ``step`` column
shows the restart). Local folders only (no fsspec URLs).
"""
from __future__ import annotations

import csv
from pathlib import Path

from lightning.pytorch.loggers import CSVLogger
from lightning.pytorch.loggers.csv_logs import ExperimentWriter
from lightning.pytorch.loggers.logger import rank_zero_experiment


class _AppendingWriter(ExperimentWriter):
    def _check_log_dir_exists(self) -> None:
        """Instead of deleting an existing metrics.csv, start from its header (rows are appended below)."""
        path = Path(self.metrics_file_path)
        if path.is_file():
            with path.open(newline="") as file:
                self.metrics_keys = next(csv.reader(file), [])


class AppendingCSVLogger(CSVLogger):
    """CSVLogger whose ``metrics.csv`` survives resumed and repeated runs of the same folder."""

    @property
    @rank_zero_experiment
    def experiment(self) -> ExperimentWriter:
        if self._experiment is None:
            self._fs.makedirs(self.root_dir, exist_ok=True)
            self._experiment = _AppendingWriter(log_dir=self.log_dir)
        return self._experiment
