from functools import cache
from pathlib import Path

import pytest
import torch
from baseline_batch import POSE_WIDTH, A, F, layout_batch, recipe_cli, train_steps

from hipkit.components.pq_vae import PQVAE1D
from hipkit.systems.probtalk import ProbTalk

PQ = dict(hidden=16, code_dim=8, codes=16, groups=4, downsample=8)
SMALL = dict(face_dim=F, audio_hidden=8, context_hidden=8, width=16, layers=1, heads=2, refiner_width=16,
             refiner_layers=1, window=16, overlap=8, context_frames=6)


def make_probtalk(layout="beat2", seed=0, **kwargs):
    torch.manual_seed(seed)
    return ProbTalk(PQVAE1D(layout, **PQ, face_dim=F), A, **{**SMALL, **kwargs})


@cache
def trained():
    model = make_probtalk()
    train_steps(model, layout_batch("beat2", t=16), 10)
    return model.eval()


def sample(model, batch, seed):
    torch.manual_seed(seed)
    with torch.no_grad():
        return model.predict_step({k: v for k, v in batch.items() if k != "pose"})


@pytest.mark.parametrize("layout", ["beat", "beat2"])
def test_shapes_on_both_layouts(layout):
    model, batch = make_probtalk(layout), layout_batch(layout, t=20)  # 20 frames: not a multiple of 8
    model.train()
    out = model(batch)
    assert "pose" not in out
    assert set(model.losses(batch, out)) == {"ce", "refine_rec", "refine_velocity", "loss"}
    model.eval()
    out = model(batch)
    assert out["pose"].shape == (2, 20, POSE_WIDTH[layout]) and out["face"].shape == (2, 20, F)
    generation = sample(model, batch, 0)
    assert generation["pose"].shape == (2, 20, POSE_WIDTH[layout]) and generation["face"].shape == (2, 20, F)
    assert set(model.stages()) == {"pq_vae"}
    assert not any(p.requires_grad for p in model.pq_vae.parameters())


def test_the_pq_vae_and_the_windows_are_checked():
    with pytest.raises(ValueError, match="whole pose of layout 'beat2' and face_dim=5"):
        ProbTalk(PQVAE1D("beat2", **PQ), A, **SMALL)
    with pytest.raises(ValueError, match="multiples of the PQ-VAE's down-sampling 8"):
        make_probtalk(window=20)
    with pytest.raises(ValueError, match="speaker id 29 >= speakers=3"):
        make_probtalk(speakers=3)(layout_batch("beat2", t=16) | {"speaker": torch.tensor([0, 29])})


def test_one_window_is_decode_then_pq_decoder_then_refiner():
    model, batch = trained(), layout_batch("beat2", t=16)
    generation = sample(model, batch, 3)
    torch.manual_seed(3)
    audio, speaker = batch["audio_features"], batch["speaker"]
    empty = torch.zeros(2, 16)
    condition = model.condition(audio, torch.zeros(2, 16, model.pq_vae.dim), empty)
    codes = model.predictor.decode(condition, speaker, 8, 1.0, 4.5)
    expected = model.refiner(model.pq_vae.decode(codes), audio, empty, speaker)
    torch.testing.assert_close(torch.cat([generation["pose"], generation["face"]], dim=-1), expected)


def test_long_clips_are_sampled_in_windows_seeded_by_the_last_overlap_frames(monkeypatch):
    model, calls = make_probtalk().eval(), []
    generate = model.generate

    def spy(audio, motion, context, speaker):
        calls.append((audio.shape[1], context[0].tolist(), motion[0, :, 0].clone()))
        out = generate(audio, motion, context, speaker)
        calls[-1] += (out[0, :, 0].clone(),)
        return out

    monkeypatch.setattr(model, "generate", spy)
    with torch.no_grad():
        pose = model.sample(torch.randn(2, 37, A), torch.tensor([0, 1]))  # 37 frames -> 40: windows at 0, 8, 16, 24
    assert pose.shape == (2, 37, model.pq_vae.dim)
    assert [c[0] for c in calls] == [16, 16, 16, 16]
    assert calls[0][1] == [0.0] * 16 and all(c[1] == [1.0] * 8 + [0.0] * 8 for c in calls[1:])
    for previous, current in zip(calls, calls[1:]):
        torch.testing.assert_close(current[2][:8], previous[3][8:])  # seeded by the previous window's last 8
        torch.testing.assert_close(current[3][:8], current[2][:8])  # the context frames are kept
    torch.testing.assert_close(pose[0, 32:, 0], calls[-1][3][8:13])


def test_training_context_is_one_window_of_context_frames_or_none():
    model = make_probtalk(context_frames=6, context_probability=1.0)
    torch.manual_seed(0)
    mask = model.context_mask(50, 16, torch.device("cpu"))
    assert (mask.sum(1) == 6).all() and (mask.diff(dim=1).abs().sum(1) <= 2).all()  # one run of six frames
    model.context_probability = 0.0
    assert model.context_mask(5, 16, torch.device("cpu")).sum() == 0
    model.context_probability = 0.5
    rows = model.context_mask(400, 16, torch.device("cpu")).sum(1)
    assert set(rows.tolist()) == {0.0, 6.0} and 150 < int((rows > 0).sum()) < 250
    assert model.context_mask(3, 4, torch.device("cpu")).sum() == 0  # clips shorter than the window: none


def test_the_refiner_loss_skips_context_frames():
    model, batch = make_probtalk(context_probability=1.0, context_frames=8), layout_batch("beat2", t=16)
    model.train()
    torch.manual_seed(0)
    context = model.context_mask(2, 16, torch.device("cpu"))
    torch.manual_seed(0)
    out = model(batch)
    refined = {}
    model.refiner.register_forward_hook(lambda m, i, o: refined.setdefault("x", o))
    torch.manual_seed(0)
    model(batch)
    motion = torch.cat([batch["pose"], batch["face"]], dim=-1)
    free = (1 - context)[..., None]
    expected = ((refined["x"] - motion).abs() * free).sum() / (free.sum() * motion.shape[-1])
    torch.testing.assert_close(out["refine_rec"], expected)


def test_the_loss_decreases_on_a_fixed_batch_and_the_pq_vae_stays_frozen():
    model = make_probtalk()
    frozen = {k: v.clone() for k, v in model.pq_vae.state_dict().items()}
    before, after = train_steps(model, layout_batch("beat2", t=16), 15)
    assert after < before
    assert all(torch.equal(v, model.pq_vae.state_dict()[k]) for k, v in frozen.items())  # no EMA update either


def test_sampling_is_seeded_from_the_global_rng():
    model, batch = trained(), layout_batch("beat2", t=24)
    assert ProbTalk.stochastic
    first = sample(model, batch, 0)["pose"]
    assert torch.equal(first, sample(model, batch, 0)["pose"])
    assert not torch.allclose(first, sample(model, batch, 1)["pose"], atol=1e-4)


def test_a_checkpoint_round_trips_with_weights_only(tmp_path):
    import lightning as L

    model = make_probtalk()
    loader = torch.utils.data.DataLoader([layout_batch("beat2", t=16, seed=1)], batch_size=None)
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(model, loader)
    trainer.save_checkpoint(tmp_path / "probtalk.ckpt")
    checkpoint = torch.load(tmp_path / "probtalk.ckpt", weights_only=True)
    assert checkpoint["hyper_parameters"] == dict(model.hparams)
    assert any(k.startswith("pq_vae.quantizer.quantizers.3.") for k in checkpoint["state_dict"])
    fresh = make_probtalk(seed=1)
    fresh.load_state_dict(checkpoint["state_dict"])
    batch = layout_batch("beat2", t=16, seed=3)
    outputs = [sample(system.eval(), batch, 5)["pose"] for system in (model, fresh)]
    torch.testing.assert_close(outputs[0], outputs[1])


def trainable(model):
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def test_official_size():
    pq = PQVAE1D("beat2", hidden=1024, code_dim=512, codes=128, groups=4, downsample=8, face_dim=100)
    model = ProbTalk(pq, 42, face_dim=100)
    assert [len(q.codebook) for q in pq.quantizer.quantizers] == [128] * 4
    assert {q.code_dim for q in pq.quantizer.quantizers} == {128}
    assert trainable(model) == 58_658_705 and sum(p.numel() for p in pq.parameters()) == 39_641_521
    assert sum(p.numel() for p in model.predictor.parameters()) == 26_027_648


def test_probtalk_recipe_instantiates_with_hip_beat2_data_and_fgd(tmp_path):
    import yaml

    model = recipe_cli("probtalk", tmp_path).model
    assert type(model) is ProbTalk and model.layout.name == "beat2" and model.pq_vae.dim == 433
    assert set(model.stages()) == {"fgd", "pq_vae"} and model.downsample == 8
    assert trainable(model) == 559_361 and sum(p.numel() for p in model.pq_vae.parameters()) == 658_353
    recipes = Path(__file__).resolve().parents[2] / "recipes"
    recipe, hip = (yaml.safe_load((recipes / f"{name}.yaml").read_text()) for name in ("probtalk", "hip_beat2"))
    assert recipe["data"] == hip["data"] and recipe["model"]["init_args"]["fgd"] == hip["model"]["init_args"]["fgd"]


def test_probtalk_recipe_fits_two_steps_and_tests(tmp_path):
    import json
    import os

    from shrink import tiny_args

    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "probtalk.yaml"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1",
                    "--data.init_args.embedded_beat", str(tmp_path / "beat"),
                    "--stages", "{fgd: {max_epochs: 1}, pq_vae: {max_epochs: 1}}",
                    "--model.init_args.pq_vae.init_args",
                    "{layout: beat2, hidden: 16, code_dim: 8, codes: 16, groups: 4, downsample: 8, face_dim: 100}",
                    "--model.init_args.width", "16", "--model.init_args.refiner_width", "16",
                    "--model.init_args.layers", "1", "--model.init_args.refiner_layers", "1",
                    "--run_name", "probtalk"])
    run = Path(os.environ["HIPKIT_RUNS"]) / "probtalk"
    metrics = json.loads((run / "test_metrics.json").read_text())
    assert {"test/FGD", "test/BC", "test/Diversity", "test/loss", "test/ce", "test/refine_rec"} <= set(metrics)
    assert all(v == v for v in metrics.values())  # no NaN
    checkpoint = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    assert any(k.startswith("pq_vae.quantizer.quantizers.") for k in checkpoint["state_dict"])
