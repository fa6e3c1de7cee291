import json

import numpy as np
import pytest
import soundfile as sf
import torch

from hipkit.components.fgd_autoencoder import FGDAutoencoder
from hipkit.data.normalization import NormStats
from hipkit.metrics.beat_align import BeatAlign
from hipkit.metrics.speech_motion import SpeechMotionCorrelation
from hipkit.metrics.fgd import FGD

from hipkit.data.bvh import BvhSkeleton, read_bvh, beat_frame_offset, write_bvh
from hipkit.data.skeleton import BEAT141_CHANNELS, JOINTS, PARENTS
from hipkit.evaluate import evaluate, load_result
from hipkit.metrics.diversity import L1Diversity
from hipkit.metrics.face import FAD, LAD
from hipkit.metrics.srgr import SRGR

NAMES = ["jawOpen", "mouthClose", "eyeBlinkLeft"]


def write_npz_pair(root, rng, stems=("a", "b"), frames=(50, 70)):
    pred, gt = root / "pred", root / "gt"
    pred.mkdir(), gt.mkdir()
    files = {}
    for stem, t in zip(stems, frames):
        p = {"pose": rng.normal(scale=2, size=(t, 141)), "face": rng.random((t, 3)), "face_names": np.array(NAMES)}
        g = {"pose": rng.normal(scale=2, size=(t + 2, 141)), "face": rng.random((t + 2, 3)),
             "semantic": rng.random(t + 2)}
        np.savez(pred / f"{stem}.npz", **p)
        np.savez(gt / f"{stem}.npz", **g)
        files[stem] = (p, g)
    return pred, gt, files


def test_evaluate_npz_matches_metric_classes(tmp_path):
    pred, gt, files = write_npz_pair(tmp_path, np.random.default_rng(0))
    scores = evaluate(pred, gt)
    assert set(scores) == {"SRGR", "L1Diversity", "LAD", "FAD"}  # no stats/weights/audio: FGD, BeatAlign skipped
    srgr, div, lad, fad = SRGR(), L1Diversity(), LAD(NAMES), FAD()
    for p, g in files.values():
        t = len(p["pose"])  # GT is 2 frames longer: clipped to the common length
        pp, gp = torch.from_numpy(p["pose"])[None], torch.from_numpy(g["pose"][:t])[None]
        srgr.update(pp, gp, torch.from_numpy(g["semantic"][:t])[None])
        div.update(pp)
        pf, gf = torch.from_numpy(p["face"])[None], torch.from_numpy(g["face"][:t])[None]
        lad.update(pf, gf), fad.update(pf, gf)
    for name, metric in [("SRGR", srgr), ("L1Diversity", div), ("LAD", lad), ("FAD", fad)]:
        assert scores[name] == pytest.approx(metric.compute().item(), rel=1e-12), name
    assert evaluate(pred, gt, metrics=["L1Diversity"], mode="corrected").keys() == {"L1Diversity"}


def test_evaluate_fgd_and_beat_align_match_metric_classes(tmp_path):
    rng = np.random.default_rng(3)
    pred, gt, files = write_npz_pair(tmp_path, rng, frames=(16 * 15, 18 * 15))
    torch.manual_seed(0)
    encoder = FGDAutoencoder().eval()
    weights = tmp_path / "ae_300.bin"
    torch.save({"model_state": {k.replace("encoder.", "pose_encoder.", 1) if k.startswith("encoder.") else k: v
                                for k, v in encoder.state_dict().items()}}, weights)
    stats = NormStats(torch.full((141,), 1.0), torch.full((141,), 2.0), torch.zeros(3), torch.ones(3), 0.0, 0.5, "test")
    stats.save(tmp_path / "stats.npz")
    audio = tmp_path / "audio"
    audio.mkdir()
    waves = {}
    for stem, (p, _) in files.items():
        waves[stem] = (rng.normal(scale=0.1, size=len(p["pose"]) * 16000 // 15) * (rng.random() + 0.5)).astype(np.float32)
        sf.write(audio / f"{stem}.wav", waves[stem], 16000, subtype="FLOAT")
    scores = evaluate(pred, gt, metrics=["FGD", "BeatAlign", "SpeechMotion"], stats=tmp_path / "stats.npz",
                      fgd_weights=weights, audio=audio)
    fgd, align, speech = FGD(encoder), BeatAlign(), SpeechMotionCorrelation()
    for stem, (p, g) in files.items():
        t = len(p["pose"])
        pp, gp = torch.from_numpy(p["pose"])[None], torch.from_numpy(g["pose"][:t])[None]
        fgd.update(stats.normalize_pose(pp.float()), stats.normalize_pose(gp.float()))
        align.update(pp, torch.from_numpy(waves[stem] / 0.5)[None])  # official: normalised waveform (Q6)
        speech.update(pp, torch.from_numpy(waves[stem])[None])  # hipkit's measure reads the raw waveform
    assert scores["FGD"] == pytest.approx(fgd.compute().item(), rel=1e-9)
    assert scores["BeatAlign"] == pytest.approx(align.compute().item(), rel=1e-9)
    expected = speech.compute()
    assert scores["SpeechMotionCorr"] == pytest.approx(expected["SpeechMotionCorr"].item(), rel=1e-9)
    assert scores["SpeechMotionLag"] == pytest.approx(expected["SpeechMotionLag"].item(), nan_ok=True)


def beat_skeleton() -> BvhSkeleton:
    rotation = ["Zrotation", "Xrotation", "Yrotation"]
    channels = [["Xposition", "Yposition", "Zposition", *rotation]] + [rotation] * (len(JOINTS) - 1)
    return BvhSkeleton(list(JOINTS), list(PARENTS), np.zeros((len(JOINTS), 3)), channels)


def test_bvh_and_face_json_are_read_at_15_fps(tmp_path):
    rng = np.random.default_rng(1)
    motion = np.round(rng.normal(size=(80, 228)), 4)
    write_bvh(tmp_path / "x.bvh", beat_skeleton(), motion, 1 / 120)
    face = rng.random((80, 3)).round(4)
    (tmp_path / "x.json").write_text(json.dumps(
        {"names": NAMES, "frames": [{"time": k / 60, "weights": row.tolist()} for k, row in enumerate(face)]}))
    result = load_result(tmp_path, "x")
    offset = beat_frame_offset(read_bvh(tmp_path / "x.bvh").header_lines, 8)
    np.testing.assert_allclose(result.pose, motion[offset::8][:, BEAT141_CHANNELS])
    np.testing.assert_allclose(result.face, face[::4], atol=1e-6)
    assert result.face_names == NAMES


def test_evaluate_errors(tmp_path):
    pred, gt, _ = write_npz_pair(tmp_path, np.random.default_rng(2))
    with pytest.raises(ValueError, match="unknown metric"):
        evaluate(pred, gt, metrics=["FID"])
    with pytest.raises(ValueError, match="FGD needs --stats"):
        evaluate(pred, gt, metrics=["FGD"])
    (gt / "b.npz").unlink()
    with pytest.raises(ValueError, match="no ground truth for 1 result"):
        evaluate(pred, gt)
    np.savez(gt / "b.npz", pose=np.zeros((10, 140)))
    with pytest.raises(ValueError, match=r"pose must be \(T, 141\)"):
        evaluate(pred, gt)


def test_a_file_too_short_for_a_metric_is_named(tmp_path):
    pred, gt, _ = write_npz_pair(tmp_path, np.random.default_rng(1), stems=("long", "short"), frames=(200, 40))
    audio = tmp_path / "audio"
    audio.mkdir()
    for stem, frames in (("long", 200), ("short", 40)):
        sf.write(audio / f"{stem}.wav", np.random.default_rng(2).normal(0, 0.1, frames * 16000 // 15), 16000)
    import re

    with pytest.raises(ValueError, match=re.escape(f"{pred / 'short'} vs {gt / 'short'}: BeatAlign scores from 10 s")):
        evaluate(pred, gt, metrics=["BeatAlign"], audio=audio)
