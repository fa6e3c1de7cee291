from pathlib import Path

import lightning as L
import pytest
import torch
from baseline_batch import V, batches, random_batch, recipe_cli
from torch.utils.data import DataLoader

from hipkit.components.discriminator import ConvDiscriminator
from hipkit.components.enhancer import PeriodicEnhancer
from hipkit.components.periodicity import PeriodicityDisentanglement
from hipkit.systems.camn import CaMN, semantic_huber

SMALL = dict(face_dim=5, word_dim=4, hidden=8, layers=2, audio_dim=8, text_dim=8, face_feature_dim=4, label_dim=2,
             text_hidden=8, dropout=0.0)
FEATURES = 142 + 2 * 2 + 8 + 8 + 4  # pre_seq + speaker + emotion + text + fused audio + fused face


def make_camn(periodic=False, seed=0, **kwargs):
    torch.manual_seed(seed)
    parts = {}
    if periodic:
        parts = dict(pd=PeriodicityDisentanglement(channels=3, window=9, hidden=8),
                     enhancer=PeriodicEnhancer(FEATURES, channels=3, lstm_hidden=8, experts=2, gate_hidden=8,
                                               expert_hidden=8))
    return CaMN(V, **SMALL, **parts, **kwargs)


def test_outputs_and_feature_width():
    model, batch = make_camn(), random_batch()
    assert model.feature_dim == FEATURES and model.features(batch).shape == (2, 12, FEATURES)
    out = model.predict_step(batch)
    assert set(out) == {"pose"} and out["pose"].shape == (2, 12, 141)
    assert set(model.losses(batch, model(batch))) == {"loss", "reconstruction"}


def test_semantic_huber_by_hand():
    prediction = torch.tensor([[[0.0], [0.2]]])
    target = torch.tensor([[[0.04], [0.0]]])
    semantic = torch.tensor([[0.5, 1.0]])
    # weighted errors 0.06 (quadratic: 0.5 * 0.06^2 / 0.1 = 0.018) and 0.4 (linear: 0.4 - 0.05 = 0.35)
    torch.testing.assert_close(semantic_huber(prediction, target, semantic), torch.tensor((0.018 + 0.35) / 2))


def test_reconstruction_is_weighted_by_one_plus_semantic():
    model, batch = make_camn(), random_batch()
    batch["semantic"] = torch.zeros(2, 12)
    batch["semantic"][:, 6:] = 1.0
    # offset 0.3 -> weighted 0.3 (0.25) on sem 0 frames and 0.6 (0.55) on sem 1 frames: mean 0.4, x 500
    losses = model.losses(batch, {"pose": batch["pose"] + 0.3})
    torch.testing.assert_close(losses["loss"], torch.tensor(200.0))


def test_only_the_seed_frames_of_the_ground_truth_reach_the_output():
    model, batch = make_camn().eval(), random_batch()
    with torch.no_grad():
        reference = model(batch)["pose"]
        later = {**batch, "pose": batch["pose"].clone()}
        later["pose"][:, 4:] = 0.0
        assert torch.equal(model(later)["pose"], reference)
        seed = {**batch, "pose": batch["pose"].clone()}
        seed["pose"][:, 3] += 1.0
        assert not torch.allclose(model(seed)["pose"], reference)


class _Recorder(L.Callback):
    def __init__(self):
        self.discriminator, self.logged = [], []

    def on_train_epoch_end(self, trainer, module):
        self.discriminator.append([p.detach().clone() for p in module.discriminator.parameters()])
        self.logged.append(set(trainer.callback_metrics))


def _fit(model, epochs=2):
    recorder = _Recorder()
    trainer = L.Trainer(max_epochs=epochs, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, callbacks=[recorder])
    trainer.fit(model, DataLoader(batches(2, b=2, t=34), batch_size=2))
    return recorder


def _same(a, b):
    return all(torch.equal(x, y) for x, y in zip(a, b))


def test_adversarial_training_starts_at_the_given_epoch():
    model = make_camn(discriminator=ConvDiscriminator(hidden=4, layers=1, dropout=0.0), adversarial_from_epoch=1)
    start = [p.detach().clone() for p in model.discriminator.parameters()]
    recorder = _fit(model)
    assert _same(recorder.discriminator[0], start) and "train/discriminator" not in recorder.logged[0]
    assert not _same(recorder.discriminator[1], start)
    assert {"train/discriminator", "train/generator_adversarial"} <= recorder.logged[1]


def test_reconstruction_only_leaves_the_discriminator_alone():
    model = make_camn(discriminator=ConvDiscriminator(hidden=4, layers=1, dropout=0.0), adversarial_from_epoch=None)
    start = [p.detach().clone() for p in model.discriminator.parameters()]
    assert len(model.configure_optimizers()) == 1
    recorder = _fit(model)
    assert _same(recorder.discriminator[-1], start) and "train/generator_adversarial" not in recorder.logged[-1]


def test_adversarial_needs_a_discriminator():
    with pytest.raises(ValueError, match="needs a discriminator"):
        make_camn(adversarial_from_epoch=3)


def test_camn_pd_freezes_the_pd_and_trains_the_enhancer():
    model, batch = make_camn(periodic=True), random_batch()
    assert set(model.stages()) == {"pd"}
    model.train()
    assert not model.pd.training and model.enhancer.training
    out = model(batch)
    losses = model.losses(batch, out)
    expected = model.enhancer.loss(out["phase"], model.pd.sequence_parameters(batch, "clip"))
    torch.testing.assert_close(losses["parameters"], expected)
    torch.testing.assert_close(losses["loss"], losses["reconstruction"] + losses["parameters"])
    losses["loss"].backward()
    assert all(not p.requires_grad and p.grad is None for p in model.pd.parameters())
    assert sum(p.grad.abs().sum() for p in model.enhancer.parameters()) > 0
    optimised = {id(p) for p in model.configure_optimizers()[0].param_groups[0]["params"]}
    assert optimised.isdisjoint({id(p) for p in model.pd.parameters()})
    assert {id(p) for p in model.enhancer.parameters()} <= optimised


def test_camn_pd_adds_exactly_the_enhancer_and_pd():
    names = lambda m: {n.split(".")[0] for n, _ in m.named_parameters()}  # noqa: E731
    assert names(make_camn(periodic=True)) - names(make_camn()) == {"pd", "enhancer"}


def test_enhancer_width_must_match_the_fused_features():
    with pytest.raises(ValueError, match=f"feature width {FEATURES}"):
        CaMN(V, **SMALL, pd=PeriodicityDisentanglement(channels=3, window=9, hidden=8),
             enhancer=PeriodicEnhancer(FEATURES + 1, channels=3))
    with pytest.raises(ValueError, match="both pd and enhancer"):
        CaMN(V, **SMALL, pd=PeriodicityDisentanglement(channels=3, window=9, hidden=8))


def _recipe(name):
    import yaml

    return yaml.safe_load((Path(__file__).resolve().parents[2] / "recipes" / f"{name}.yaml").read_text())


@pytest.mark.parametrize("name", ["camn", "camn_pd", "s2g", "trimodal", "habibie"])
def test_baseline_recipes_share_hip_full_data_and_fgd_stage(name):
    recipe, hip = _recipe(name), _recipe("hip_full")
    assert recipe["data"] == hip["data"] and recipe["seed_everything"] == hip["seed_everything"]
    assert recipe["stages"]["fgd"] == hip["stages"]["fgd"]
    assert recipe["model"]["init_args"]["fgd"] == hip["model"]["init_args"]["fgd"]


def test_camn_pd_recipe_shares_hip_full_pd_stage():
    recipe, hip = _recipe("camn_pd"), _recipe("hip_full")
    assert recipe["stages"]["pd"] == hip["stages"]["pd"]
    assert recipe["model"]["init_args"]["pd"] == hip["model"]["init_args"]["pd"]


def test_camn_recipes_instantiate(tmp_path):
    camn = recipe_cli("camn", tmp_path).model
    assert type(camn) is CaMN and camn.pd is None and camn.adversarial_from_epoch is None
    assert camn.body_lstm.hidden_size == 128 and set(camn.stages()) == {"fgd"}
    camn_pd = recipe_cli("camn_pd", tmp_path, "--model.init_args.adversarial_from_epoch", "40").model
    assert set(camn_pd.stages()) == {"fgd", "pd"} and camn_pd.enhancer.in_dim == camn_pd.feature_dim
    assert camn_pd.adversarial_from_epoch == 40 and not any(p.requires_grad for p in camn_pd.pd.parameters())


@pytest.mark.slow
def test_camn_recipe_fits_and_tests_end_to_end(tmp_path):
    import json
    import os

    from shrink import tiny_args

    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "camn.yaml"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1",
                    "--model.init_args.hidden", "16", "--model.init_args.layers", "1",
                    "--model.init_args.text_hidden", "16", "--model.init_args.audio_channels", "4"])
    metrics = json.loads((Path(os.environ["HIPKIT_RUNS"]) / "camn" / "test_metrics.json").read_text())
    assert {"test/FGD", "test/SRGR", "test/Diversity", "test/BeatAlign", "test/loss"} <= set(metrics)
    assert all(v == v for v in metrics.values())  # no NaN


def test_camn_follows_the_pose_layout():
    torch.manual_seed(0)
    model = CaMN(V, **SMALL, layout="beat2")
    batch = {**random_batch(), "pose": torch.randn(2, 12, 333)}
    assert model.feature_dim == FEATURES - 142 + 334
    out = model(batch)
    assert out["pose"].shape == (2, 12, 333)
    with pytest.raises(ValueError, match="pd.layout='beat' must equal CaMN's layout 'beat2'"):
        CaMN(V, **SMALL, layout="beat2", pd=PeriodicityDisentanglement(channels=3, window=9, hidden=8),
             enhancer=PeriodicEnhancer(334 + FEATURES - 142, channels=3, layout="beat2"))
    with pytest.raises(ValueError, match="discriminator.pose_dim=141 must be the width of the pose layout 'beat2'"):
        CaMN(V, **SMALL, layout="beat2", discriminator=ConvDiscriminator())
