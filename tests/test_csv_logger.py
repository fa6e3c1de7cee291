"""AppendingCSVLogger: an earlier metrics.csv is kept and appended to, never deleted."""
import csv

from hipkit.csv_logger import AppendingCSVLogger


def rows(path):
    with path.open(newline="") as file:
        return list(csv.DictReader(file))


def test_a_second_logger_in_the_folder_appends_and_widens_the_header(tmp_path):
    first = AppendingCSVLogger(save_dir=str(tmp_path), name="run", version="")
    first.log_metrics({"train/loss": 1.0}, step=3)
    first.save()
    resumed = AppendingCSVLogger(save_dir=str(tmp_path), name="run", version="")
    resumed.log_metrics({"train/loss": 0.5, "val/FGD": 9.0}, step=7)
    resumed.save()
    resumed.log_metrics({"train/loss": 0.25}, step=8)
    resumed.save()
    assert rows(tmp_path / "run" / "metrics.csv") == [
        {"step": "3", "train/loss": "1.0", "val/FGD": ""},
        {"step": "7", "train/loss": "0.5", "val/FGD": "9.0"},
        {"step": "8", "train/loss": "0.25", "val/FGD": ""},
    ]
