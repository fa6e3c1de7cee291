"""wandb as a user sees it: a fit's run and its stages' runs in one group, reused stages linked, read back offline."""
import json
import warnings
from pathlib import Path

import pytest
import wandb
from lightning.pytorch.utilities.warnings import PossibleUserWarning

from hipkit.lightning_cli import _frozen_stages_expected
from test_stages import fit as toy_fit
from toy_system import ToyStage, ToySystem
from wandb_records import offline_runs

RECIPES = Path(__file__).parents[1] / "recipes"


def fit(tmp_path, name, **overrides):
    """``test_stages.fit``, then the run finished as at the end of a ``hipkit fit`` process (``WandbLogger`` leaves
    it open)."""
    toy_fit(tmp_path, name=name, **overrides)
    wandb.finish()


def test_stage_runs_join_their_run_and_a_reused_stage_is_linked(tmp_path, wandb_offline, capsys, recwarn):
    fit(tmp_path, name="toy")
    stage, system = offline_runs(tmp_path / "runs" / "toy" / "wandb")
    assert (stage.run["display_name"], stage.run["run_group"], stage.run["job_type"]) == ("toy/encoder", "toy", "stage")
    assert stage.config["stage"] == "encoder" and stage.rows_with("train/loss")
    assert (system.run["display_name"], system.run["run_group"], system.run["job_type"]) == ("toy", "toy", "fit")
    link = system.config["stages"]["encoder"]
    (folder,) = (tmp_path / "runs" / ".stages").glob("encoder-*")
    assert link == {**json.loads((folder / "stage.json").read_text()), "folder": folder.name}
    assert link["wandb_run"] == stage.run["run_id"] and link["key"] == stage.config["key"]
    assert "test/mse" in system.summary
    assert "frozen stages (encoder) stay in eval mode (2 modules): expected" in capsys.readouterr().out
    assert not [w for w in recwarn if "in eval mode" in str(w.message)]

    fit(tmp_path, name="again", **{"model.init_args.lr": 0.01})  # reuses the stage: no stage run, a link
    (system,) = offline_runs(tmp_path / "runs" / "again" / "wandb")
    assert system.run["run_group"] == "again" and system.config["stages"]["encoder"] == link


def test_ablation_environment_groups_the_run_and_its_stages(tmp_path, wandb_offline, monkeypatch):
    monkeypatch.setenv("WANDB_RUN_GROUP", "plan")
    monkeypatch.setenv("WANDB_JOB_TYPE", "ablation")
    monkeypatch.setenv("WANDB_TAGS", "plan,full")
    wandb.teardown()  # wandb reads its environment when it sets up (an ablation's child is a new process)
    fit(tmp_path, name="full")
    stage, system = offline_runs(tmp_path / "runs" / "full" / "wandb")
    assert [(r.run["run_group"], r.run["job_type"], r.run["tags"]) for r in (stage, system)] == [
        ("plan", "stage", ["plan", "full"]), ("plan", "ablation", ["plan", "full"])]


def test_the_eval_mode_warning_is_dropped_only_when_the_frozen_stages_explain_it(capsys):
    def warn_at_fit_start(model):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with _frozen_stages_expected(model):
                warnings.warn("Found 2 module(s) in eval mode at the start of training.", PossibleUserWarning)
        return caught

    system = ToySystem(ToyStage())
    assert not warn_at_fit_start(system) and "expected" in capsys.readouterr().out
    system.head.eval()  # a module outside the stages: Lightning's warning stays
    assert len(warn_at_fit_start(system)) == 1 and "expected" not in capsys.readouterr().out


@pytest.mark.slow
def test_hip_full_job_as_one_wandb_group(tmp_path, wandb_offline, capsys):
    """The main recipe, shrunk: its three stages and the system in one group, the media at the due epoch."""
    from hipkit.cli import main
    from shrink import tiny_args

    every_epoch = tmp_path / "every_epoch.yaml"
    every_epoch.write_text("trainer:\n  callbacks:\n    - class_path: hipkit.export.callback.VideoLoggingCallback\n"
                           "      init_args: {every_n_epochs: 1}\n")
    main(["fit", "--config", str(RECIPES / "hip_full.yaml"), "--config", str(every_epoch), *tiny_args(tmp_path, 4),
          "--trainer.limit_train_batches", "2", "--trainer.limit_val_batches", "2", "--run_name", "hip_full"])
    wandb.finish()
    *stages, system = offline_runs(tmp_path / "runs" / "hip_full" / "wandb")
    assert {(r.run["display_name"], r.run["run_group"], r.run["job_type"]) for r in stages} == {
        (f"hip_full/{name}", "hip_full", "stage") for name in ("fgd", "pd", "face")}
    assert {r.run["run_id"] for r in stages} == {link["wandb_run"] for link in system.config["stages"].values()}
    assert (system.run["run_group"], system.run["job_type"]) == ("hip_full", "fit")
    assert [row["trainer/global_step"] for row in system.rows_with("val/clip")] == [2, 4]
    assert system.rows_with("val/clip/periodicity") and system.rows_with("val/clip/manifold")
    assert {"test/FGD", "test/SRGR", "test/BeatAlign", "test/LAD", "test/FAD"} <= set(system.summary)
    assert "frozen stages (fgd, face, pd) stay in eval mode" in capsys.readouterr().out
