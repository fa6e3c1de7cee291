from functools import cache
from pathlib import Path

import pytest
import torch
from baseline_batch import A, F, V, layout_batch, train_steps

from hipkit.components.global_motion import GlobalMotion
from hipkit.components.vqvae import VQVAE1D
from hipkit.systems.emage import EMAGE, mask_ratio

VQ = dict(hidden=16, code_dim=8, codes=16, downsample=1, residual_layers=1)
SMALL = dict(speakers=30, hidden=16, heads=2, audio_f=8, motion_f=8, word_dim=6, face_layers=1, word_layers=1,
             motion_layers=1, pose_length=16, pre_frames=4)


def make_emage(seed=0, **kwargs):
    torch.manual_seed(seed)
    stages = (VQVAE1D("beat2", "jaw", **VQ, face_dim=F), VQVAE1D("beat2", "upper", **VQ),
              VQVAE1D("beat2", "hands", **VQ), VQVAE1D("beat2", ["lower", "translation"], **VQ),
              GlobalMotion("beat2", hidden=8, residual_layers=1))
    return EMAGE(*stages, A, V, **{**SMALL, **kwargs})


@cache
def trained():
    model = make_emage()
    train_steps(model, layout_batch("beat2", t=16), 10)
    return model.eval()


def test_shapes_losses_and_frozen_stages_on_beat2_batches():
    model, batch = make_emage(), layout_batch("beat2", t=16)
    model.train()
    out = model(batch)
    assert set(out) == {"targets", "full", "self", "word"} and "pose" not in out
    assert out["full"]["latent"]["hands"].shape == (2, 16, 8) and out["word"]["logits"]["face"].shape == (2, 16, 16)
    assert set(model.losses(batch, out)) == {"latent_full", "code_full", "latent_self", "code_self", "latent_word",
                                             "code_word", "loss"}
    model.eval()
    out = model(batch)
    assert out["pose"].shape == (2, 16, 333) and out["face"].shape == (2, 16, F) and "self" not in out
    assert set(model.losses(batch, out)) == {"latent_full", "code_full", "loss"}
    generation = model.predict_step({k: v for k, v in batch.items() if k not in ("pose", "face")})
    assert generation["pose"].shape == (2, 16, 333) and generation["face"].shape == (2, 16, F)
    assert set(model.stages()) == {"face_vq", "upper_vq", "hands_vq", "lower_vq", "global_motion"}
    assert not any(p.requires_grad for stage in model.stages().values() for p in stage.parameters())


def test_the_losses_are_the_weighted_latent_mse_and_code_cross_entropy():
    model, batch = make_emage(face_code_weight=0.5), layout_batch("beat2", t=16)
    model.eval()
    out = model(batch)
    terms = model.losses(batch, out)
    latent = sum(torch.mean((out["full"]["latent"][p] - out["targets"][p][1]) ** 2) for p in out["targets"])
    code = 0.0
    for part, weight in {"face": 0.5, "upper": 1.0, "hands": 1.0, "lower": 1.0}.items():
        log_p = out["full"]["logits"][part].log_softmax(-1)
        code += weight * -log_p.gather(-1, out["targets"][part][0][..., None]).mean()
    torch.testing.assert_close(terms["latent_full"], 3.0 * latent)
    torch.testing.assert_close(terms["code_full"], code)
    torch.testing.assert_close(terms["loss"], 3.0 * latent + code)


def test_generation_is_the_decoded_argmax_codes_and_deterministic():
    model, batch = trained(), layout_batch("beat2", t=16)
    assert not EMAGE.stochastic
    torch.manual_seed(0)
    with torch.no_grad():
        pose = model(batch)["pose"]
        mask = torch.ones(2, 16, 333, dtype=torch.bool)
        mask[:, :4] = False
        out = model.network(batch["audio_features"], batch["word"], batch["speaker"], batch["pose"], mask)
        codes = {p: logits.argmax(-1) for p, logits in out["logits"].items()}
        codes["face"] = model.parts.vqs["face"].quantizer.nearest(out["latent"]["face"])
        expected = model.parts.decode(codes, batch["pose"][:, 0, 330:])[0]
        torch.manual_seed(1)
        again = model(batch)["pose"]
    torch.testing.assert_close(pose, expected)
    assert torch.equal(pose, again)


def test_long_clips_are_generated_in_windows_seeded_by_the_previous_window(monkeypatch):
    model, batch = trained(), layout_batch("beat2", t=40)  # windows [0, 16), [12, 28), [24, 40)
    calls = []
    forward = model.network.forward

    def recording(audio, words, speaker, motion, mask, use_word=True):
        calls.append((audio.shape[1], motion.clone(), mask.clone()))
        return forward(audio, words, speaker, motion, mask, use_word)

    monkeypatch.setattr(model.network, "forward", recording)
    with torch.no_grad():
        pose = model.predict_step(batch)["pose"]
    full, *windows = calls  # the full-generation loss pass over the whole clip, then the generation windows
    assert pose.shape == (2, 40, 333) and full[0] == 40 and [c[0] for c in windows] == [16, 16, 16]
    assert all(not m[:, :4].any() and m[:, 4:].all() for _, _, m in windows)
    torch.testing.assert_close(windows[0][1], batch["pose"][:, :16])  # the first window's seed: the batch's pose
    assert not torch.allclose(windows[1][1][:, :4], batch["pose"][:, 12:16])  # later seeds: the decoded pose
    with pytest.raises(ValueError, match="longer than pre_frames=4"):
        model.predict_step({k: v[:, :4] if v.ndim > 1 else v for k, v in batch.items()})


def test_the_mask_ratio_schedule_and_seeded_masks():
    assert mask_ratio(0, 400) == pytest.approx(0.05) and mask_ratio(200, 400) == pytest.approx(0.525)
    assert mask_ratio(400, 400) == mask_ratio(900, 400) == pytest.approx(1.0)
    model, batch = make_emage(), layout_batch("beat2", t=16)
    model.train()

    def masked_pass(seed):
        torch.manual_seed(seed)
        return model(batch)["self"]["latent"]["upper"]

    assert torch.equal(masked_pass(3), masked_pass(3))
    assert not torch.allclose(masked_pass(3), masked_pass(4))
    with pytest.raises(ValueError, match="0 <= pre_frames < pose_length"):
        make_emage(pre_frames=16)


def test_the_loss_decreases_on_a_fixed_batch_and_the_stages_stay_frozen():
    model = make_emage()
    frozen = {k: v.clone() for k, v in model.parts.state_dict().items()}
    before, after = train_steps(model, layout_batch("beat2", t=16), 15)
    assert after < 0.9 * before
    assert all(torch.equal(v, model.parts.state_dict()[k]) for k, v in frozen.items())


def test_a_checkpoint_round_trips_with_weights_only(tmp_path):
    import lightning as L

    model = make_emage()
    loader = torch.utils.data.DataLoader([layout_batch("beat2", t=16, seed=1)], batch_size=None)
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(model, loader)
    trainer.save_checkpoint(tmp_path / "emage.ckpt")
    checkpoint = torch.load(tmp_path / "emage.ckpt", weights_only=True)
    assert checkpoint["hyper_parameters"] == dict(model.hparams)
    assert any(k.startswith("parts.vqs.hands.") for k in checkpoint["state_dict"])
    fresh = make_emage(seed=1)
    fresh.load_state_dict(checkpoint["state_dict"])
    batch = layout_batch("beat2", t=20, seed=3)
    with torch.no_grad():
        outputs = [system.eval().predict_step(batch)["pose"] for system in (model, fresh)]
    torch.testing.assert_close(outputs[0], outputs[1])


def test_official_and_cpu_sizes():
    official = dict(hidden=256, code_dim=256, codes=256, downsample=1)
    stages = (VQVAE1D("beat2", "jaw", **official, face_dim=100), VQVAE1D("beat2", "upper", **official),
              VQVAE1D("beat2", "hands", **official), VQVAE1D("beat2", ["lower", "translation"], **official,
                                                             residual_layers=4), GlobalMotion(hidden=256,
                                                                                               residual_layers=6))
    model = EMAGE(*stages, 42, 11195)
    count = sum(p.numel() for p in model.network.parameters())
    assert count == 128_716_949
    size = {name: sum(p.numel() for p in module.parameters()) for name, module in model.network.named_children()}
    # the release's MAGE_Transformer, module by module (built from models/emage.py at d 768, vocabulary 11195)
    assert (size["face_decoder"], size["word_hints"], size["self_encoder"]) == (28_363_776, 56_727_552, 4_727_040)
    assert (size["part_decoders"], size["to_part"], size["classifiers"]) == (3 * 7_090_944, 3 * 1_181_184,
                                                                             4 * 394_240)
    assert size["feature_to_face"] == 393_984 and size["body_hints_face"] == size["body_hints_body"] == 394_240
    assert size["fusion_face"] - sum(p.numel() for p in model.network.fusion_face.audio.parameters()) == \
        3_358_500 + 77_056 + 262_656  # word embedding, its Linear and at_attn, as the release's
    assert sum(p.numel() for p in model.parts.parameters()) == 11_455_400


def test_emage_recipe_fits_two_steps_and_tests(tmp_path):
    import json
    import os

    import numpy as np
    import soundfile as sf
    from shrink import tiny_args

    from hipkit.data.beat2 import read_beat2_npz
    from hipkit.generate import generate
    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "emage.yaml"
    stages = "{" + ", ".join(f"{s}: {{max_epochs: 1}}" for s in ("fgd", "face_vq", "upper_vq", "hands_vq",
                                                                 "lower_vq", "global_motion")) + "}"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1",
                    "--data.init_args.embedded_beat", str(tmp_path / "beat"), "--stages", stages,
                    "--model.init_args.hidden", "16", "--model.init_args.audio_f", "8",
                    "--model.init_args.motion_f", "8", "--run_name", "emage"])
    run = Path(os.environ["HIPKIT_RUNS"]) / "emage"
    model = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    metrics = json.loads((run / "test_metrics.json").read_text())
    assert {"test/FGD", "test/BC", "test/Diversity", "test/loss", "test/latent_full", "test/code_full"} <= set(metrics)
    assert all(v == v for v in metrics.values())  # no NaN
    assert any(k.startswith("parts.global_motion.") for k in model["state_dict"])
    speech = tmp_path / "speech.wav"
    sf.write(speech, 0.3 * np.sin(2 * np.pi * 180 * np.arange(3 * 16000) / 16000), 16000)
    written = generate(run / "checkpoints" / "last.ckpt", speech, tmp_path / "out", video=False)
    motion = read_beat2_npz(written["npz"])  # 90 frames: two windows of the 64-frame model
    assert motion.poses.shape == (90, 165) and motion.expressions.shape == (90, 100) and motion.trans.shape == (90, 3)


def test_emage_recipe_instantiates_at_the_cpu_size_on_hip_beat2_data(tmp_path):
    import yaml
    from baseline_batch import recipe_cli

    model = recipe_cli("emage", tmp_path).model
    assert type(model) is EMAGE and model.layout.name == "beat2" and model.parts.face_dim == 100
    assert (model.parts.codes, model.parts.code_dim, model.mask_epochs) == (256, 64, 40)
    assert sum(p.numel() for p in model.parameters() if p.requires_grad) == 2_459_085
    assert sum(p.numel() for p in model.parts.parameters()) == 503_080
    optimizer = model.configure_optimizers()[0]
    assert type(optimizer) is torch.optim.Adam and optimizer.defaults["betas"] == (0.5, 0.999)
    assert model.gradient_clip == 0.99 and optimizer.defaults["lr"] == 5e-4
    recipes = Path(__file__).resolve().parents[2] / "recipes"
    recipe, hip = (yaml.safe_load((recipes / f"{name}.yaml").read_text()) for name in ("emage", "hip_beat2"))
    assert recipe["data"] == hip["data"] and recipe["stages"]["fgd"] == hip["stages"]["fgd"]
    assert recipe["model"]["init_args"]["fgd"] == hip["model"]["init_args"]["fgd"]
