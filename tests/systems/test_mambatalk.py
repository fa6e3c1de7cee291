from pathlib import Path

import pytest
import torch
from baseline_batch import A, F, V, layout_batch, train_steps

from hipkit.components.global_motion import GlobalMotion
from hipkit.components.mambatalk_net import MambaTalkNet
from hipkit.components.vqvae import VQVAE1D
from hipkit.systems.emage import EMAGE, PartCodeTrainer
from hipkit.systems.mambatalk import MambaTalk

VQ = dict(hidden=16, code_dim=8, codes=16, downsample=1, residual_layers=1)
SMALL = dict(speakers=30, hidden=16, heads=2, audio_f=8, motion_f=8, word_dim=6, face_layers=2, word_layers=1,
             motion_layers=1, part_heads=2, pose_length=16, pre_frames=4)


def part_stages() -> tuple:
    return (VQVAE1D("beat2", "jaw", **VQ, face_dim=F), VQVAE1D("beat2", "upper", **VQ),
            VQVAE1D("beat2", "hands", **VQ), VQVAE1D("beat2", ["lower", "translation"], **VQ),
            GlobalMotion("beat2", hidden=8, residual_layers=1))


def make_mambatalk(seed=0, **kwargs):
    torch.manual_seed(seed)
    return MambaTalk(*part_stages(), A, V, **{**SMALL, **kwargs})


def test_shapes_losses_frozen_stages_and_the_network():
    model, batch = make_mambatalk(), layout_batch("beat2", t=16)
    assert isinstance(model, PartCodeTrainer) and type(model.network) is MambaTalkNet and not MambaTalk.stochastic
    model.train()
    out = model(batch)
    assert set(out) == {"targets", "full", "self", "word"}
    assert out["full"]["latent"]["hands"].shape == (2, 16, 8) and out["word"]["logits"]["face"].shape == (2, 16, 16)
    terms = model.losses(batch, out)
    latent = sum(torch.mean((out["full"]["latent"][p] - out["targets"][p][1]) ** 2) for p in out["targets"])
    code = sum(torch.nn.functional.cross_entropy(out["full"]["logits"][p].flatten(0, 1), out["targets"][p][0].flatten())
               for p in ("upper", "hands", "lower"))  # cf = 0: no face term in the full pass
    torch.testing.assert_close(terms["latent_full"], 3.0 * latent)
    torch.testing.assert_close(terms["code_full"], code)
    model.eval()
    generation = model.predict_step({k: v for k, v in batch.items() if k not in ("pose", "face")})
    assert generation["pose"].shape == (2, 16, 333) and generation["face"].shape == (2, 16, F)
    assert set(model.stages()) == {"face_vq", "upper_vq", "hands_vq", "lower_vq", "global_motion"}
    assert not any(p.requires_grad for stage in model.stages().values() for p in stage.parameters())


def test_the_network_reads_the_unmasked_pose_only_and_ignores_use_word():
    model, batch = make_mambatalk(), layout_batch("beat2", t=16)
    net = model.network.eval()
    mask = torch.ones(2, 16, 333, dtype=torch.bool)
    mask[:, :4] = False
    args = batch["audio_features"], batch["word"], batch["speaker"]
    with torch.no_grad():
        out = net(*args, batch["pose"], mask)["latent"]
        changed = batch["pose"].clone()
        changed[:, 4:] += 1.0  # masked frames: replaced by the learned query
        same = net(*args, changed, mask, use_word=False)["latent"]
        changed[:, :4] += 1.0
        moved = net(*args, changed, mask)["latent"]
    for part in out:
        torch.testing.assert_close(same[part], out[part])
        assert not torch.allclose(moved[part], out[part])
    with pytest.raises(ValueError, match="motion and mask must be"):
        net(*args, batch["pose"][..., :330], mask)


def test_the_loss_decreases_on_a_fixed_batch_and_generation_is_deterministic():
    model = make_mambatalk()
    frozen = {k: v.clone() for k, v in model.parts.state_dict().items()}
    before, after = train_steps(model, layout_batch("beat2", t=16), 10)
    assert after < 0.9 * before
    assert all(torch.equal(v, model.parts.state_dict()[k]) for k, v in frozen.items())
    model.eval()
    batch = layout_batch("beat2", t=28, seed=2)  # two windows
    with torch.no_grad():
        torch.manual_seed(0)
        first = model.predict_step(batch)["pose"]
        torch.manual_seed(1)
        assert torch.equal(first, model.predict_step(batch)["pose"]) and first.shape == (2, 28, 333)


def test_a_checkpoint_round_trips_with_weights_only(tmp_path):
    import lightning as L

    model = make_mambatalk()
    loader = torch.utils.data.DataLoader([layout_batch("beat2", t=16, seed=1)], batch_size=None)
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(model, loader)
    trainer.save_checkpoint(tmp_path / "mambatalk.ckpt")
    checkpoint = torch.load(tmp_path / "mambatalk.ckpt", weights_only=True)
    assert checkpoint["hyper_parameters"] == dict(model.hparams)
    assert any(k.startswith("network.local_scan.face_scan.layers.1.mixer.A_log") for k in checkpoint["state_dict"])
    fresh = make_mambatalk(seed=1)
    fresh.load_state_dict(checkpoint["state_dict"])
    batch = layout_batch("beat2", t=20, seed=3)
    with torch.no_grad():
        outputs = [system.eval().predict_step(batch)["pose"] for system in (model, fresh)]
    torch.testing.assert_close(outputs[0], outputs[1])


def test_official_size_module_by_module():
    net = MambaTalkNet(333, 42, 11195)
    count = lambda m: sum(p.numel() for p in m.parameters())
    assert count(net) == 136_748_181
    attention = 4 * 768 * 768 + 4 * 768  # in/out projections of one 768-wide attention
    mamba_layer = 3_770_880 + (768 * 1536 + 768 * 768) + 4 * 768  # mixer, GatedMLP(768), two LayerNorms
    local = net.local_scan
    assert count(local.word_hints) == 8 * (2 * attention + 2 * (768 * 768 + 768) + 6 * 768)  # 8 decoder layers
    assert count(local.face_scan) == 4 * mamba_layer + 2 * 768 + 768 * 768 + 768
    encoder_layer = attention + 2 * (768 * 768 + 768) + 4 * 768
    assert count(local.part_scans["upper"]) == encoder_layer + mamba_layer + 2 * 768
    assert count(net.global_scan.self_encoder) == count(net.global_scan.speaker_attention) == encoder_layer
    assert count(net.global_scan.audio_scan) == 3_533_312  # MambaScan(512, MLP 1024, out 512)


def test_mambatalk_recipe_instantiates_and_fits_two_steps(tmp_path):
    import json
    import os

    from baseline_batch import recipe_cli
    from shrink import tiny_args

    from hipkit.lightning_cli import HipkitCLI

    model = recipe_cli("mambatalk", tmp_path / "cpu").model
    assert type(model) is MambaTalk and model.parts.face_dim == 100 and model.mask_epochs == 40
    assert sum(p.numel() for p in model.parameters() if p.requires_grad) == 2_851_597
    optimizer = model.configure_optimizers()[0]
    assert optimizer.defaults["betas"] == (0.5, 0.999) and optimizer.defaults["lr"] == 5e-4
    recipe = Path(__file__).resolve().parents[2] / "recipes" / "mambatalk.yaml"
    stages = "{" + ", ".join(f"{s}: {{max_epochs: 1}}" for s in ("fgd", "face_vq", "upper_vq", "hands_vq",
                                                                 "lower_vq", "global_motion")) + "}"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1",
                    "--data.init_args.embedded_beat", str(tmp_path / "beat"), "--stages", stages,
                    "--model.init_args.hidden", "16", "--model.init_args.audio_f", "8",
                    "--model.init_args.motion_f", "8", "--model.init_args.part_heads", "2",
                    "--run_name", "mambatalk"])
    run = Path(os.environ["HIPKIT_RUNS"]) / "mambatalk"
    checkpoint = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    metrics = json.loads((run / "test_metrics.json").read_text())
    assert {"test/FGD", "test/BC", "test/Diversity", "test/loss", "test/latent_full", "test/code_full"} <= set(metrics)
    assert all(v == v for v in metrics.values())
    assert any(k.startswith("network.global_scan.audio_scan.") for k in checkpoint["state_dict"])


@pytest.mark.parametrize("system", ["MAGETransformer", "MambaTalkNet"])
def test_both_networks_name_themselves_and_the_expected_shapes_on_bad_inputs(system):
    model = make_mambatalk() if system == "MambaTalkNet" else EMAGE(
        *part_stages(), A, V, speakers=30, hidden=16, heads=2, audio_f=8, motion_f=8, word_dim=6,
        face_layers=1, word_layers=1, self_layers=1, part_layers=1, motion_layers=1, pose_length=16)
    batch = layout_batch("beat2", t=16)
    pose = batch["pose"]
    mask = torch.zeros_like(pose, dtype=torch.bool)
    with pytest.raises(ValueError, match=rf"{system}: motion and mask must be \(B, T, {pose.shape[-1]}\), audio "
                                         r"\(B, T, A\), words \(B, T\), speaker \(B,\); got .*\(2, 15\)"):
        model.network(batch["audio_features"], batch["word"][:, :15], batch["speaker"], pose, mask)
