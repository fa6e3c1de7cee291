from functools import cache
from pathlib import Path

import pytest
import torch
from baseline_batch import POSE_WIDTH, A, F, layout_batch, recipe_cli, train_steps

from hipkit.systems.diffsheg import DiffSHEG

SMALL = dict(audio_width=8, audio_latent=8, d_model=16, layers=2, heads=2, ff=16, face_dim=F, ddim_steps=5,
             window=10, overlap=3)


def make_diffsheg(layout="beat", seed=0, audio_dim=A, **kwargs):
    torch.manual_seed(seed)
    return DiffSHEG(audio_dim, layout=layout, **{**SMALL, **kwargs})


@cache
def trained():
    model = make_diffsheg()
    train_steps(model, layout_batch("beat", t=10), 5)
    return model.eval()


def sample(model, batch, seed):
    torch.manual_seed(seed)
    with torch.no_grad():
        return model.predict_step({k: v for k, v in batch.items() if k not in ("pose", "face")})


@pytest.mark.parametrize("layout", ["beat", "beat2"])
def test_shapes_on_both_layouts(layout):
    model, batch = make_diffsheg(layout), layout_batch(layout, t=10)
    model.train()
    out = model(batch)
    assert "pose" not in out and set(model.losses(batch, out)) == {"eps", "velocity", "x0", "loss"}
    model.eval()
    out = model(batch)
    assert out["pose"].shape == (2, 10, POSE_WIDTH[layout]) and out["face"].shape == (2, 10, F)
    generation = sample(model, batch, 0)
    assert generation["pose"].shape == (2, 10, POSE_WIDTH[layout]) and generation["face"].shape == (2, 10, F)
    assert model.diffusion.steps == 1000 and model.diffusion.prediction == "eps"


def test_the_gesture_net_does_not_backpropagate_into_the_expression_net():
    model, batch = make_diffsheg(), layout_batch("beat", t=10)
    for p in model.parameters():  # the zero-initialised outputs would hide every path
        torch.nn.init.normal_(p, 0.0, 0.2)
    x_t = torch.randn(2, 10, 141 + F, requires_grad=True)
    t = torch.tensor([10, 500])
    eps = model.denoise(x_t, t, (batch["audio_features"], batch["speaker"]))
    eps[..., :141].sum().backward()  # the pose's eps only
    assert all(p.grad is None or not p.grad.any() for p in model.expression.parameters())
    assert any(p.grad is not None and p.grad.any() for p in model.gesture.parameters())
    model.zero_grad()
    x_t.grad = None
    face_x_t = x_t.detach().clone()
    face_x_t[..., 141:] += 1.0
    pose_eps = model.denoise(face_x_t, t, (batch["audio_features"], batch["speaker"]))[..., :141]
    assert not torch.allclose(pose_eps, eps[..., :141].detach())  # ...but it does read the face


def test_the_loss_decreases_on_a_fixed_batch():
    before, after = train_steps(make_diffsheg(), layout_batch("beat", t=10), 15)
    assert after < before


def test_sampling_is_seeded_from_the_global_rng():
    model, batch = trained(), layout_batch("beat", t=10)
    assert DiffSHEG.stochastic
    first, again, other = (sample(model, batch, seed) for seed in (0, 0, 1))
    assert all(torch.equal(first[k], again[k]) for k in ("pose", "face"))
    assert not torch.allclose(first["pose"], other["pose"], atol=1e-4)


def test_long_sequences_are_outpainted_with_the_overlap_known():
    model, batch = trained(), layout_batch("beat", t=23)  # windows [0, 10), [7, 17), [14, 23)
    assert model.repaint == dict(jump_length=3, jump_n_sample=5, start=0.6, blend=True)  # the release's BEAT test
    calls = []
    ddim = model.diffusion.ddim_sample

    def spy(*args, **kwargs):
        calls.append((args[1], kwargs, ddim(*args, **kwargs)))
        return calls[-1][2]

    model.diffusion.ddim_sample = spy
    try:
        out = sample(model, batch, 0)
    finally:
        del model.diffusion.ddim_sample
    assert out["pose"].shape == (2, 23, 141) and out["face"].shape == (2, 23, F)
    assert [shape[1] for shape, _, _ in calls] == [10, 10, 9] and calls[0][1]["known"] is None
    known, path, blend = (calls[1][1][k] for k in ("known", "path", "blend"))
    torch.testing.assert_close(known[:, :3], calls[0][2][:, 7:10])  # window 2 started from window 1's last 3
    assert path[0] == 3 and len(path) == 4  # int(0.6 x 5) = 3 levels down; no jumps in range(0, 3 - 3, 3)
    torch.testing.assert_close(blend[0, :3, 0], torch.tensor([0.0, 0.5, 1.0]))
    joint = torch.cat([out["pose"], out["face"]], dim=-1)
    torch.testing.assert_close(joint[:, 7], known[:, 0])  # blend weight 0: the known frame itself
    assert torch.isfinite(joint).all()


def test_a_checkpoint_round_trips_with_weights_only(tmp_path):
    import lightning as L

    model = make_diffsheg()
    loader = torch.utils.data.DataLoader([layout_batch("beat", seed=1, t=10)], batch_size=None)
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(model, loader)
    trainer.save_checkpoint(tmp_path / "diffsheg.ckpt")
    checkpoint = torch.load(tmp_path / "diffsheg.ckpt", weights_only=True)
    assert checkpoint["hyper_parameters"] == dict(model.hparams)
    fresh = make_diffsheg(seed=1)
    fresh.load_state_dict(checkpoint["state_dict"])
    batch = layout_batch("beat", seed=3, t=10)
    outputs = [sample(system.eval(), batch, 5) for system in (model, fresh)]
    torch.testing.assert_close(outputs[0]["pose"], outputs[1]["pose"])


def test_the_settings_are_checked():
    with pytest.raises(ValueError, match="overlap < window"):
        make_diffsheg(overlap=10)
    with pytest.raises(ValueError, match="ddim_steps"):
        make_diffsheg(ddim_steps=0)
    model = make_diffsheg().eval()
    with pytest.raises(ValueError, match="raise speakers"):
        model({**layout_batch("beat", t=10), "speaker": torch.tensor([0, 30])})


def test_official_size():
    model = DiffSHEG(64)
    assert 150e6 < sum(p.numel() for p in model.parameters()) < 155e6  # the release: ~155 M with its HuBERT branch
    assert (model.ddim_steps, model.window, model.overlap, model.diffusion.steps) == (25, 34, 4, 1000)


def test_diffsheg_recipe_instantiates_and_shares_a2g_data_and_fgd_stage(tmp_path):
    import yaml

    model = recipe_cli("diffsheg", tmp_path).model
    assert type(model) is DiffSHEG and model.audio_dim == 42 and model.layout.name == "beat"
    assert (model.diffusion.steps, model.ddim_steps) == (1000, 25)
    fgd = {id(p) for p in model.stages()["fgd"].parameters()}
    assert 0.9e6 < sum(p.numel() for p in model.parameters() if id(p) not in fgd) < 1.1e6
    recipes = Path(__file__).resolve().parents[2] / "recipes"
    recipe, a2g = (yaml.safe_load((recipes / f"{name}.yaml").read_text()) for name in ("diffsheg", "a2g"))
    assert recipe["data"] == a2g["data"] and recipe["stages"]["fgd"] == a2g["stages"]["fgd"]
    assert recipe["model"]["init_args"]["fgd"] == a2g["model"]["init_args"]["fgd"]


def test_diffsheg_recipe_fits_two_steps_and_tests(tmp_path):
    import json
    import os

    from shrink import tiny_args

    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "diffsheg.yaml"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1",
                    "--stages", "{fgd: {max_epochs: 1}}", "--model.init_args.layers", "1",
                    "--model.init_args.ddim_steps", "5"])
    run = Path(os.environ["HIPKIT_RUNS"]) / "diffsheg"
    metrics = json.loads((run / "test_metrics.json").read_text())
    assert {"test/FGD", "test/SRGR", "test/Diversity", "test/BeatAlign", "test/LAD", "test/FAD", "test/loss",
            "test/eps", "test/velocity", "test/x0"} <= set(metrics)
    assert all(v == v for v in metrics.values())  # no NaN
    checkpoint = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    assert any(k.startswith("gesture.") for k in checkpoint["state_dict"])


def test_the_hubert_branch_at_the_release_size():
    from hipkit.systems.diffsheg import HubertEncoder

    assert sum(p.numel() for p in HubertEncoder(1024).parameters()) == 1024 * 128 * 3 + 2 * 128 + 128 * 128 * 3
    plain, with_hubert = DiffSHEG(128), DiffSHEG(128 + 1024, hubert_dim=1024)
    count = [sum(p.numel() for p in m.parameters()) for m in (plain, with_hubert)]
    assert count[0] == 152_438_384 + 64 * 128  # no branch: the model as before (152,438,384 at audio_dim 64)
    # two encoders + every layer's condition LN and Linear(., 2 d_model) 128 inputs wider, 2 x 8 layers
    assert count[1] - count[0] == 2 * 442_624 + 16 * (2 * 128 + 128 * 1024)
    assert 155e6 < count[1] < 156e6 and with_hubert.audio_in.in_features == 128  # the release's ~155 M
    assert not any("hubert" in k for k in plain.state_dict())
    with pytest.raises(ValueError, match="hubert_dim"):
        make_diffsheg(hubert_dim=A)


def test_the_hubert_branch_reads_a_local_hubert_checkpoints_features(tmp_path):
    pytest.importorskip("transformers")
    import numpy as np
    from tiny_wav2vec2 import save_tiny_hubert

    from hipkit.audio.concat import ConcatFeatures
    from hipkit.audio.librosa_features import LibrosaFeatures
    from hipkit.audio.wav2vec2 import Wav2Vec2Features

    mel, hubert = LibrosaFeatures(), Wav2Vec2Features(save_tiny_hubert(tmp_path / "hubert"), model_type="hubert")
    encoder = ConcatFeatures([mel, hubert])
    wave = (0.1 * np.random.default_rng(0).standard_normal(16000)).astype(np.float32)
    features = encoder.frames(wave, 10, "wave")  # 10 frames at 15 fps
    assert encoder.dim == mel.dim + 24 == features.shape[1]
    np.testing.assert_array_equal(features[:, mel.dim:], hubert.encode(wave, 10))
    model = make_diffsheg(audio_dim=encoder.dim, hubert_dim=hubert.dim).eval()
    assert model.audio_in.in_features == mel.dim and model.expression.hubert is not None
    for p in model.parameters():  # the zero-initialised outputs would hide every path
        torch.nn.init.normal_(p, 0.0, 0.2)
    audio = torch.from_numpy(features)[None].expand(2, -1, -1)
    x_t, t, speaker = torch.randn(2, 10, 141 + F), torch.tensor([10, 500]), torch.tensor([0, 1])
    eps = model.denoise(x_t, t, (audio, speaker))
    other = audio.clone()
    other[..., mel.dim:] = torch.flip(other[..., mel.dim:], dims=[1])  # other HuBERT, the same mel
    eps_other = model.denoise(x_t, t, (other, speaker))
    assert not torch.allclose(eps[..., :141], eps_other[..., :141]) and not torch.allclose(eps[..., 141:],
                                                                                        eps_other[..., 141:])
    batch = {**layout_batch("beat", t=10), "audio_features": audio}
    model.train()
    model.zero_grad()
    model.losses(batch, model(batch))["loss"].backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.expression.hubert.parameters())


def test_the_recipe_takes_hubert_through_the_datamodules_audio_encoder(tmp_path):
    pytest.importorskip("transformers")
    import json

    from tiny_wav2vec2 import save_tiny_hubert

    from hipkit.audio.concat import ConcatFeatures

    hubert = save_tiny_hubert(tmp_path / "hubert")
    encoder = {"class_path": "ConcatFeatures", "init_args": {"encoders": [
        {"class_path": "LibrosaFeatures"},
        {"class_path": "Wav2Vec2Features", "init_args": {"model_dir": str(hubert), "model_type": "hubert"}}]}}
    cli = recipe_cli("diffsheg", tmp_path, "--data.init_args.audio_encoder", json.dumps(encoder),
                     "--model.init_args.audio_dim", "66", "--model.init_args.hubert_dim", "24")
    audio_encoder = cli.datamodule.audio_encoder
    assert type(audio_encoder) is ConcatFeatures and audio_encoder.dim == 66
    assert [e.dim for e in audio_encoder.encoders] == [42, 24] and audio_encoder.encoders[1].model_type == "hubert"
    assert cli.model.hubert_dim == 24 and cli.model.gesture.hubert is not None
