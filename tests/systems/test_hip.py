from functools import partial

import batches
import pytest
import torch

from hipkit.components.decoders import BodyDecoder, HandDecoder
from hipkit.components.enhancer import PeriodicEnhancer
from hipkit.components.face import FaceGenerator
from hipkit.components.fusion import FusionNet
from hipkit.components.periodicity import PeriodicityDisentanglement
from hipkit.data.layout import BEAT2
from hipkit.systems.base import check_data_dims
from hipkit.systems.hip import HIP
from hipkit.systems.pose_loss import pose_error

A, V, F, H = 6, 20, 5, 8  # audio width, vocabulary, blendshapes, hidden widths
random_batch = partial(batches.random_batch, audio_dim=A, face_dim=F, vocab=V)


def make_face():
    return FaceGenerator(A, V, face_dim=F, word_dim=4, fusion_dim=H, hidden=H)


def make_pd(channels=3, **kwargs):
    return PeriodicityDisentanglement(channels=channels, window=9, hidden=H, **kwargs)


def make_hip(face=True, periodic=True, channels=3, seed=0, **kwargs):
    torch.manual_seed(seed)
    return HIP(
        fusion=FusionNet(A, V, face_dim=H if face else 0, word_dim=4, hidden=H, out_dim=H),
        body=BodyDecoder(H, hidden=H), hands=HandDecoder(H, hidden=H),
        face=make_face() if face else None,
        pd=make_pd(channels) if periodic else None,
        enhancer=PeriodicEnhancer(H, channels=channels, lstm_hidden=H, experts=3, gate_hidden=H, expert_hidden=H)
        if periodic else None,
        **kwargs,
    )


def test_full_model_outputs_and_loss_terms():
    model, batch = make_hip(), random_batch()
    out = model.predict_step(batch)
    assert set(out) == {"pose", "face"} and out["pose"].shape == (2, 12, 141) and out["face"].shape == (2, 12, F)
    losses = model.losses(batch, model(batch))
    assert set(losses) == {"loss", "reconstruction", "parameters"}
    torch.testing.assert_close(losses["loss"], losses["reconstruction"] + losses["parameters"])


def test_parameter_loss_targets_come_from_the_frozen_pd():
    model, batch = make_hip(pd_targets="sliding"), random_batch()
    model.eval()
    out = model(batch)
    expected = model.enhancer.loss(out["phase"], model.pd.sequence_parameters(batch, "sliding"))
    torch.testing.assert_close(model.losses(batch, out)["parameters"], expected)


def test_test_step_scores_whole_files_with_sliding_targets():
    model, batch = make_hip().eval(), random_batch(b=1, t=20)
    with torch.no_grad():
        out = model(batch)
        expected = model.losses(batch, out, "sliding")["loss"]
        assert not torch.allclose(expected, model.losses(batch, out)["loss"])  # default "clip" differs
        result = model.test_step(batch, 0)
    torch.testing.assert_close(result["loss"], expected)
    assert torch.equal(result["pose"], out["pose"]) and torch.equal(result["face"], out["face"])


def test_reconstruction_is_l1_plus_weighted_velocity_l1():
    model, batch = make_hip(periodic=False, velocity_weight=2.0), random_batch()
    ramp = torch.arange(12.0).reshape(1, 12, 1) * 0.1  # error 0.0..1.1: mean 0.55, differences 0.1
    losses = model.losses(batch, {"pose": batch["pose"] + ramp})
    torch.testing.assert_close(losses["loss"], torch.tensor(0.55 + 2.0 * 0.1))


def test_gradients_reach_trained_parts_and_not_frozen_stages():
    model, batch = make_hip(), random_batch()
    model.train()
    model.losses(batch, model(batch))["loss"].backward()
    for name in ("fusion", "body", "hands", "enhancer"):
        grads = [p.grad for p in getattr(model, name).parameters()]
        assert all(g is not None for g in grads) and sum(g.abs().sum() for g in grads) > 0, name
    for name in ("face", "pd"):
        assert all(not p.requires_grad and p.grad is None for p in getattr(model, name).parameters()), name
    optimised = {id(p) for group in model.configure_optimizers().param_groups for p in group["params"]}
    assert optimised == {id(p) for p in model.parameters() if p.requires_grad}


def test_frozen_stages_stay_in_eval_mode():
    model = make_hip()
    model.train()
    assert model.training and model.fusion.training and model.enhancer.training
    assert not model.face.training and not model.pd.training
    assert not model.pd.non_periodic[1].training  # its BatchNorm keeps the pretrained statistics


def test_state_dict_round_trip_reproduces_outputs(tmp_path):
    model, batch = make_hip(seed=0).eval(), random_batch()
    torch.save(model.state_dict(), tmp_path / "hip.pt")
    other = make_hip(seed=1).eval()
    assert not torch.equal(other(batch)["pose"], model(batch)["pose"])
    other.load_state_dict(torch.load(tmp_path / "hip.pt", weights_only=True))
    for key in ("pose", "face"):
        assert torch.equal(other(batch)[key], model(batch)[key])


def test_stage_checkpoints_are_loaded_frozen(tmp_path):
    torch.manual_seed(5)
    pd, face = make_pd(), make_face()
    torch.save(pd.state_dict(), tmp_path / "pd.pt")
    torch.save({"state_dict": face.state_dict(), "epoch": 3}, tmp_path / "face.ckpt")  # Lightning layout
    model = make_hip(pd_checkpoint=tmp_path / "pd.pt", face_checkpoint=tmp_path / "face.ckpt")
    for stage, trained in ((model.pd, pd), (model.face, face)):
        for (name, got), want in zip(stage.state_dict().items(), trained.state_dict().values()):
            assert torch.equal(got, want), name
        assert not any(p.requires_grad for p in stage.parameters())


def test_load_stage_errors_are_clear(tmp_path):
    torch.save(make_pd(channels=2).state_dict(), tmp_path / "pd2.pt")
    with pytest.raises(ValueError, match="do not fit the configured PeriodicityDisentanglement"):
        make_hip().load_stage("pd", tmp_path / "pd2.pt")
    with pytest.raises(ValueError, match="'face' is not a stage"):
        make_hip(face=False).load_stage("face", tmp_path / "pd2.pt")


def test_ablations_change_the_module_set_and_still_run():
    batch = random_batch()
    no_face = make_hip(face=False)
    assert no_face.face is None and no_face.fusion.face_dim == 0
    assert set(no_face.predict_step(batch)) == {"pose"}
    no_periodic = make_hip(periodic=False)
    assert no_periodic.pd is None and no_periodic.enhancer is None
    assert "parameters" not in no_periodic.losses(batch, no_periodic(batch))
    names = lambda m: {n.split(".")[0] for n, _ in m.named_parameters()}  # noqa: E731
    assert names(make_hip()) - names(no_periodic) == {"pd", "enhancer"}
    assert names(make_hip()) - names(no_face) == {"face"}
    two_channels = make_hip(channels=2)
    assert two_channels(batch)["phase"].A.shape == (2, 12, 2)
    torch.manual_seed(0)
    no_np = HIP(FusionNet(A, V, word_dim=4, hidden=H, out_dim=H), BodyDecoder(H, hidden=H),
                HandDecoder(H, hidden=H), pd=make_pd(non_periodic=False),
                enhancer=PeriodicEnhancer(H, channels=3, lstm_hidden=H, expert_hidden=H))
    assert no_np.pd.non_periodic is None and torch.isfinite(no_np.losses(batch, no_np(batch))["loss"])


def test_inconsistent_assembly_is_rejected():
    fusion = FusionNet(A, V, face_dim=0, word_dim=4, hidden=H, out_dim=H)
    body, hands = BodyDecoder(H, hidden=H), HandDecoder(H, hidden=H)
    with pytest.raises(ValueError, match="both pd and enhancer"):
        HIP(fusion, body, hands, pd=make_pd())
    with pytest.raises(ValueError, match="enhancer.channels=2 must equal pd.channels=3"):
        HIP(fusion, body, hands, pd=make_pd(), enhancer=PeriodicEnhancer(H, channels=2))
    with pytest.raises(ValueError, match="fusion.face_dim=0 must be the face generator's hidden"):
        HIP(fusion, body, hands, face=make_face())
    with pytest.raises(ValueError, match="hands.in_dim=4 must equal fusion.out_dim=8"):
        HIP(fusion, body, HandDecoder(4, hidden=H))


def test_lightning_loop_logs_val_loss(tmp_path):
    import lightning as L

    model = make_hip()
    loader = torch.utils.data.DataLoader([random_batch(b=1, seed=i) for i in range(2)], batch_size=None)
    trainer = L.Trainer(max_steps=2, limit_val_batches=2, logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(model, loader, loader)
    assert torch.isfinite(trainer.callback_metrics["val/loss"])
    assert not model.pd.training and not model.face.training
    predictions = trainer.predict(model, loader)
    assert predictions[0]["pose"].shape == (1, 12, 141)


def test_a_checkpoint_holds_no_modules_and_loads_with_weights_only(tmp_path):
    import lightning as L

    model = make_hip()
    assert dict(model.hparams) == {"face_checkpoint": None, "pd_checkpoint": None, "velocity_weight": 1.0,
                                   "parameter_weight": 1.0, "pd_targets": "clip", "metrics_mode": "official",
                                   "pose_loss": "l1"}
    loader = torch.utils.data.DataLoader([random_batch(b=1, seed=0)], batch_size=None)
    trainer = L.Trainer(max_steps=1, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(model, loader)
    trainer.save_checkpoint(tmp_path / "hip.ckpt")
    checkpoint = torch.load(tmp_path / "hip.ckpt", weights_only=True)  # modules in the hparams would fail here
    assert checkpoint["hyper_parameters"] == dict(model.hparams)
    fresh = make_hip(seed=1)
    fresh.load_state_dict(checkpoint["state_dict"])
    batch = random_batch(b=1, seed=3)
    model.eval(), fresh.eval()
    torch.testing.assert_close(fresh(batch)["pose"], model(batch)["pose"])


def test_config_with_short_class_names_instantiates_an_ablation():
    from jsonargparse import ArgumentParser

    from hipkit.registry import load_plugins

    load_plugins()
    parser = ArgumentParser()
    parser.add_class_arguments(HIP, "model")
    config = parser.parse_object({"model": {
        "fusion": {"class_path": "FusionNet", "init_args": {"audio_dim": A, "vocab_size": V, "word_dim": 4,
                                                            "hidden": H, "out_dim": H}},
        "body": {"class_path": "BodyDecoder", "init_args": {"in_dim": H, "hidden": H}},
        "hands": {"class_path": "HandDecoder", "init_args": {"in_dim": H, "hidden": H}},
        "face": None,
        "pd": {"class_path": "PeriodicityDisentanglement", "init_args": {"channels": 2, "window": 9, "hidden": H}},
        "enhancer": {"class_path": "PeriodicEnhancer", "init_args": {"in_dim": H, "channels": 2}},
        "optimizer": {"class_path": "torch.optim.Adam", "init_args": {"lr": 5e-4}},
    }})
    model = parser.instantiate_classes(config).model
    assert model.face is None and model.pd.channels == 2
    assert model.configure_optimizers().param_groups[0]["lr"] == 5e-4
    assert model.predict_step(random_batch())["pose"].shape == (2, 12, 141)


def test_pd_trained_alone_by_lightning_loads_into_hip(tmp_path):
    import lightning as L

    torch.manual_seed(0)
    pd = make_pd()
    loader = torch.utils.data.DataLoader([random_batch(b=2, seed=i) for i in range(2)], batch_size=None)
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(pd, loader, loader)
    trainer.save_checkpoint(tmp_path / "pd.ckpt")
    model = make_hip(pd_checkpoint=tmp_path / "pd.ckpt")
    for name, value in pd.state_dict().items():
        assert torch.equal(model.pd.state_dict()[name], value), name


def make_beat2_hip(**kwargs):
    torch.manual_seed(0)
    return HIP(
        fusion=FusionNet(A, V, face_dim=0, word_dim=4, hidden=H, out_dim=H),
        body=BodyDecoder(H, hidden=H, layout="beat2"), hands=HandDecoder(H, hidden=H, layout="beat2"),
        pd=make_pd(layout="beat2", fps=30),
        enhancer=PeriodicEnhancer(H, channels=3, lstm_hidden=H, experts=3, gate_hidden=H, expert_hidden=H,
                                  layout="beat2"),
        **kwargs,
    )


def test_hip_on_the_beat2_layout_with_the_geodesic_loss():
    model, batch = make_beat2_hip(pose_loss="geodesic"), random_batch(layout=BEAT2)
    out = model(batch)
    assert out["pose"].shape == (2, 12, 333) and model.pd.signal_dim == 165  # velocity of 55 joints
    losses = model.losses(batch, out)
    error = out["pose"] - batch["pose"]
    expected = pose_error(out["pose"], batch["pose"], BEAT2, "geodesic") + error.diff(dim=1).abs().mean()
    torch.testing.assert_close(losses["reconstruction"], expected)
    losses["loss"].backward()
    assert model.body.head.weight.grad.abs().sum() > 0 and model.hands.head.weight.grad.abs().sum() > 0


def test_parts_of_another_layout_are_refused():
    fusion = FusionNet(A, V, face_dim=0, word_dim=4, hidden=H, out_dim=H)
    with pytest.raises(ValueError, match="hands.layout='beat' must equal body.layout='beat2'"):
        HIP(fusion, BodyDecoder(H, hidden=H, layout="beat2"), HandDecoder(H, hidden=H))
    with pytest.raises(ValueError, match="pd.layout='beat' must equal body.layout='beat2'"):
        HIP(fusion, BodyDecoder(H, hidden=H, layout="beat2"), HandDecoder(H, hidden=H, layout="beat2"),
            pd=make_pd(), enhancer=PeriodicEnhancer(H, channels=3, layout="beat2"))
    with pytest.raises(ValueError, match="pose_loss must be 'l1' or 'geodesic' .* on layout 'beat' \\(euler\\)"):
        HIP(fusion, BodyDecoder(H, hidden=H), HandDecoder(H, hidden=H), pose_loss="geodesic")


def test_a_model_of_another_layout_than_the_data_is_refused():
    class Beat2Data:
        layout = BEAT2

    with pytest.raises(ValueError, match="HIP.layout='beat' but the data's poses have layout 'beat2': build the "
                                         "model from components of the data's layout"):
        check_data_dims(make_hip(face=False, periodic=False), Beat2Data())
    check_data_dims(make_beat2_hip(), Beat2Data())  # the same layout passes
