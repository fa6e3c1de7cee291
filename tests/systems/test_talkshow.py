from functools import cache
from pathlib import Path

import pytest
import torch
from baseline_batch import POSE_WIDTH, A, F, layout_batch, recipe_cli, train_steps

from hipkit.components.vqvae import WindowVQVAE1D
from hipkit.systems.talkshow import TalkSHOW

BODY = {"beat": "body", "beat2": ["upper", "lower", "jaw", "eyes", "translation"]}
VQ = dict(hidden=16, code_dim=8, codes=16)
SMALL = dict(audio_hidden=16, prior_layers=3, prior_width=16, face_width=8, face_dim=F)


def make_talkshow(layout="beat", seed=0, **kwargs):
    torch.manual_seed(seed)
    body, hands = WindowVQVAE1D(layout, BODY[layout], **VQ), WindowVQVAE1D(layout, "hands", **VQ)
    return TalkSHOW(body, hands, A, **{**SMALL, **kwargs})


@cache
def trained():
    model = make_talkshow()
    train_steps(model, layout_batch("beat"), 10)
    return model.eval()


def sample(model, batch, seed, **kwargs):
    torch.manual_seed(seed)
    with torch.no_grad():
        return model.predict_step({k: v for k, v in batch.items() if k != "pose"}, **kwargs)["pose"]


@pytest.mark.parametrize("layout", ["beat", "beat2"])
def test_shapes_on_both_layouts(layout):
    model, batch = make_talkshow(layout), layout_batch(layout, t=18)  # 18 frames: not a multiple of 4
    model.train()
    out = model(batch)
    assert out["face"].shape == (2, 18, F) and "pose" not in out
    assert set(model.losses(batch, out)) == {"prior_ce", "body_ce", "hand_ce", "face", "loss"}
    model.eval()
    out = model(batch)
    assert out["pose"].shape == (2, 18, POSE_WIDTH[layout]) and out["face"].shape == (2, 18, F)
    generation = model.predict_step({k: v for k, v in batch.items() if k != "pose"})
    assert generation["pose"].shape == (2, 18, POSE_WIDTH[layout]) and generation["face"].shape == (2, 18, F)
    assert set(model.stages()) == {"body_vq", "hand_vq"}
    assert not any(p.requires_grad for vq in model.stages().values() for p in vq.parameters())


def test_the_pose_is_the_frozen_decoders_output_merged_into_the_layout():
    model, batch = make_talkshow().eval(), layout_batch("beat", t=16)
    torch.manual_seed(3)
    pose = sample(model, batch, 3)
    torch.manual_seed(3)
    audio = model.audio_encoder(batch["audio_features"])
    body, hand = model.prior.sample(audio, batch["speaker"], 1.0)
    expected = model.layout.merge(model.body_vq.decode(body), model.hand_vq.decode(hand))
    torch.testing.assert_close(pose, expected)


def test_the_vq_stages_pair_the_layout_and_learn_from_cropped_windows():
    body = WindowVQVAE1D("beat", "hands", **VQ)
    with pytest.raises(ValueError, match="body_vq must encode the body channels"):
        TalkSHOW(body, WindowVQVAE1D("beat", "hands", **VQ), A, **SMALL)
    with pytest.raises(ValueError, match="same downsample and codes"):
        TalkSHOW(WindowVQVAE1D("beat", "body", **VQ), WindowVQVAE1D("beat", "hands", **{**VQ, "codes": 8}), A,
                 **SMALL)
    vq = WindowVQVAE1D("beat", "body", **VQ)
    assert torch.isfinite(vq.training_step(layout_batch("beat", t=34), 0))  # 34 frames: the first 32 are encoded


@pytest.mark.parametrize("layout", ["beat", "beat2"])
def test_the_loss_decreases_on_a_fixed_batch(layout):
    model = make_talkshow(layout)
    frozen = {k: v.clone() for k, v in model.body_vq.state_dict().items()}
    before, after = train_steps(model, layout_batch(layout), 15)
    assert after < before
    assert all(torch.equal(v, model.body_vq.state_dict()[k]) for k, v in frozen.items())  # no EMA update either


def test_sampling_is_seeded_from_the_global_rng():
    model, batch = trained(), layout_batch("beat")
    assert TalkSHOW.stochastic
    assert torch.equal(sample(model, batch, 0), sample(model, batch, 0))
    assert not torch.allclose(sample(model, batch, 0), sample(model, batch, 1), atol=1e-4)


def test_near_zero_temperature_is_deterministic():
    model, batch = trained(), layout_batch("beat")
    model.temperature = 1e-6
    try:
        assert torch.equal(sample(model, batch, 0), sample(model, batch, 1))
    finally:
        model.temperature = 1.0
    with pytest.raises(ValueError, match="temperature must be > 0"):
        make_talkshow(temperature=0.0)


def test_a_checkpoint_round_trips_with_weights_only(tmp_path):
    import lightning as L

    model = make_talkshow()
    loader = torch.utils.data.DataLoader([layout_batch("beat", seed=1)], batch_size=None)
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path)
    trainer.fit(model, loader)
    trainer.save_checkpoint(tmp_path / "talkshow.ckpt")
    checkpoint = torch.load(tmp_path / "talkshow.ckpt", weights_only=True)
    assert checkpoint["hyper_parameters"] == dict(model.hparams)
    assert any(k.startswith("body_vq.") for k in checkpoint["state_dict"])
    fresh = make_talkshow(seed=1)
    fresh.load_state_dict(checkpoint["state_dict"])
    batch = layout_batch("beat", seed=3)
    outputs = [sample(system.eval(), batch, 5) for system in (model, fresh)]
    torch.testing.assert_close(outputs[0], outputs[1])


def test_talkshow_recipe_instantiates_and_shares_a2g_data_and_fgd_stage(tmp_path):
    import yaml

    model = recipe_cli("talkshow", tmp_path).model
    assert type(model) is TalkSHOW and model.audio_dim == 42 and model.layout.name == "beat"
    assert set(model.stages()) == {"fgd", "body_vq", "hand_vq"}
    assert (model.body_vq.dim, model.hand_vq.dim, model.downsample) == (27, 114, 4)
    assert 0.8e6 < sum(p.numel() for p in model.parameters() if p.requires_grad) < 0.95e6
    recipes = Path(__file__).resolve().parents[2] / "recipes"
    recipe, a2g = (yaml.safe_load((recipes / f"{name}.yaml").read_text()) for name in ("talkshow", "a2g"))
    assert recipe["data"] == a2g["data"] and recipe["stages"]["fgd"] == a2g["stages"]["fgd"]
    assert recipe["model"]["init_args"]["fgd"] == a2g["model"]["init_args"]["fgd"]


def test_official_size():
    body = WindowVQVAE1D("beat", "body", hidden=1024, code_dim=64, codes=2048)
    hands = WindowVQVAE1D("beat", "hands", hidden=1024, code_dim=64, codes=2048)
    model = TalkSHOW(body, hands, 64, speakers=4)
    assert sum(p.numel() for p in model.prior.parameters()) == 23_522_816  # the release's GatedPixelCNN
    assert 1.1e6 < sum(p.numel() for p in model.audio_encoder.parameters()) < 1.3e6


def test_talkshow_recipe_fits_two_steps_and_tests(tmp_path):
    import json
    import os

    import numpy as np
    import soundfile as sf
    from shrink import tiny_args

    from hipkit.generate import generate
    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "talkshow.yaml"
    small = "{layout: beat, hidden: 16, code_dim: 8, codes: 16"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1",
                    "--stages", "{fgd: {max_epochs: 1}, body_vq: {max_epochs: 1}, hand_vq: {max_epochs: 1}}",
                    "--model.init_args.body_vq.init_args", small + ", group: body}",
                    "--model.init_args.hand_vq.init_args", small + ", group: hands}",
                    "--model.init_args.prior_layers", "2", "--model.init_args.prior_width", "8"])
    run = Path(os.environ["HIPKIT_RUNS"]) / "talkshow"
    metrics = json.loads((run / "test_metrics.json").read_text())
    assert {"test/FGD", "test/SRGR", "test/Diversity", "test/BeatAlign", "test/LAD", "test/FAD", "test/loss",
            "test/prior_ce", "test/face"} <= set(metrics)
    assert all(v == v for v in metrics.values())  # no NaN
    checkpoint = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    assert any(k.startswith("hand_vq.") for k in checkpoint["state_dict"])
    speech = tmp_path / "speech.wav"
    sf.write(speech, 0.3 * np.sin(2 * np.pi * 180 * np.arange(2 * 16000) / 16000), 16000)
    written = generate(run / "checkpoints" / "last.ckpt", speech, tmp_path / "out", video=False)
    assert "bvh" in written and written["bvh"].is_file()


def test_talkshows_face_reads_a_local_wav2vec2_checkpoints_features(tmp_path):
    pytest.importorskip("transformers")
    import json
    import os

    from shrink import tiny_args
    from tiny_wav2vec2 import save_tiny_wav2vec2

    from hipkit.audio.wav2vec2 import Wav2Vec2Features
    from hipkit.lightning_cli import HipkitCLI

    checkpoint = save_tiny_wav2vec2(tmp_path / "w2v", conv_stride=(5, 64))  # 50 frames a second, as the base model
    encoder = {"class_path": "Wav2Vec2Features", "init_args": {"model_dir": str(checkpoint)}}
    recipe = Path(__file__).resolve().parents[2] / "recipes" / "talkshow.yaml"
    small = "{layout: beat, hidden: 16, code_dim: 8, codes: 16"
    cli = HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "0",
                          "--trainer.limit_test_batches", "1",
                          "--stages", "{fgd: {max_epochs: 1}, body_vq: {max_epochs: 1}, hand_vq: {max_epochs: 1}}",
                          "--model.init_args.body_vq.init_args", small + ", group: body}",
                          "--model.init_args.hand_vq.init_args", small + ", group: hands}",
                          "--model.init_args.prior_layers", "2", "--model.init_args.prior_width", "8",
                          "--data.init_args.audio_encoder", json.dumps(encoder), "--model.init_args.audio_dim", "32",
                          "--model.init_args.fgd", "null"])
    assert type(cli.datamodule.audio_encoder) is Wav2Vec2Features and cli.trainer.global_step == 2
    metrics = json.loads((Path(os.environ["HIPKIT_RUNS"]) / "talkshow" / "test_metrics.json").read_text())
    assert metrics["test/face"] == metrics["test/face"]  # tested, no NaN
    batch = next(iter(cli.datamodule.train_dataloader()))
    audio, speaker = batch["audio_features"][:2], batch["speaker"][:1].expand(2)
    assert audio.shape[-1] == 32 and not torch.allclose(audio[0], audio[1])
    model = cli.model.eval()
    with torch.no_grad():
        face = model.face(audio, speaker)
        assert not torch.allclose(face[0], face[1], atol=1e-4)  # different audio, same speaker -> different face
        same = model.face(audio[:1].expand(2, -1, -1), speaker)
    torch.testing.assert_close(same[0], same[1])
