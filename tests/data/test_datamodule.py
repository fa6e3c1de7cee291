"""BeatDataModule: batches of the ARCHITECTURE.md contract from the embedded corpus, config, bad files, word ids."""
import json

import numpy as np
import pytest
import torch
from beat_fixture_files import FrameEnergy, write_corpus

import hipkit.data.prepare as prepare_module
from hipkit.audio.text import Vocabulary
from hipkit.data.cache import PreprocessCache
from hipkit.data.corpus_datamodule import word_ids
from hipkit.data.datamodule import BeatDataModule
from hipkit.data.synth import synthesize

STEMS = ["2_scott_0_9_9", "2_scott_0_57_57", "2_scott_0_1_1", "4_lawrence_0_10_10", "4_lawrence_0_58_58",
         "4_lawrence_0_2_2"]


@pytest.fixture(scope="module")
def embedded(tmp_path_factory):
    """The real synthetic corpus (0.3 min: 12 takes of 4 s), 1 take per speaker and split, default encoder."""
    folder = tmp_path_factory.mktemp("embedded")
    synthesize(folder / "corpus", minutes=0.3, seed=0, progress=False)
    module = BeatDataModule(root=folder / "corpus", cache_dir=folder / "cache", batch_size=4, max_files=1,
                            synthesize_if_missing=False)
    module.prepare_data()
    module.setup("fit")
    return module


CONTRACT = {"pose": ((141,), torch.float32), "positions": ((47, 3), torch.float32), "face": ((51,), torch.float32),
            "audio_features": ((42,), torch.float32), "word": ((), torch.int64), "emotion": ((), torch.int64),
            "semantic": ((), torch.float32)}


def _check_contract(batch, batch_size, frames, samples):
    assert set(batch) == set(CONTRACT) | {"audio", "speaker"}
    for key, (tail, dtype) in CONTRACT.items():
        assert batch[key].shape == (batch_size, frames, *tail) and batch[key].dtype == dtype, key
    assert batch["audio"].shape == (batch_size, samples) and batch["audio"].dtype == torch.float32
    assert batch["speaker"].shape == (batch_size,) and batch["speaker"].dtype == torch.int64


def test_train_val_test_batches_follow_the_contract(embedded):
    _check_contract(next(iter(embedded.train_dataloader())), 4, 34, 36266)
    val = next(iter(embedded.val_dataloader()))
    _check_contract(val, len(val["pose"]), 34, 36266)
    test = list(embedded.test_dataloader())
    assert len(test) == 4  # one whole 4 s file per speaker
    for batch in test:
        _check_contract(batch, 1, 60, 64000)
    assert sorted(b["speaker"].item() for b in test) == [1, 3, 5, 7]


def test_properties(embedded):
    assert embedded.face_names == [n for n in embedded.face_names if n != "tongueOut"] and len(embedded.face_names) == 51
    assert embedded.vocab_size == len(embedded.vocab) > 4
    assert (embedded.audio_dim, embedded.pose_fps, embedded.speaker_ids) == (42, 15, [2, 4, 6, 8])
    assert embedded.stats.pose_mean.shape == (141,) and embedded.stats.face_std.shape == (51,)


def test_test_batch_denormalises_to_the_cached_raw_arrays(embedded):
    batch = next(iter(embedded.test_dataloader()))
    take = next(t for t in embedded._prepare(progress=False).takes if t.split == "test")
    raw = PreprocessCache.load(take.path)
    np.testing.assert_allclose(embedded.stats.denormalize_pose(batch["pose"][0]), raw["pose"], atol=1e-3)
    keep = [list(raw["face_names"]).index(n) for n in embedded.face_names]
    np.testing.assert_allclose(embedded.stats.denormalize_face(batch["face"][0]), raw["face"][:, keep], atol=1e-5)
    np.testing.assert_array_equal(batch["audio"][0], raw["audio"])
    assert batch["word"].max() < embedded.vocab_size and (batch["word"] > 3).any()


def test_audio_features_are_standardised_with_train_statistics(embedded):
    takes = embedded._prepare(progress=False).takes
    raw = {t.split: PreprocessCache.load(t.path)["audio_features"] for t in takes if t.speaker == 2}
    mean, std = embedded.audio_feature_stats
    train = np.concatenate([PreprocessCache.load(t.path)["audio_features"] for t in takes if t.split == "train"])
    np.testing.assert_allclose(mean, train.mean(0), rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(std, train.std(0), rtol=1e-5)
    assert np.abs(train).max() > 50  # raw MFCCs: the scale the standardisation removes
    test = next(b for b in embedded.test_dataloader() if b["speaker"].item() == 1)
    np.testing.assert_allclose(test["audio_features"][0], (raw["test"] - mean) / std, rtol=1e-5, atol=1e-5)


def test_word_ids_follow_beats_rules():
    vocab = Vocabulary(["hello", "world"])
    transcript = np.array(["hello", " ", "", "zebra", "world!"])
    ids = word_ids(transcript, np.array([0, 1, 2, 3, 4, -1, 0]), vocab)
    assert ids.tolist() == [4, 0, 0, 3, 5, 3, 4]  # word, " " -> PAD, blank -> PAD, unknown -> UNK, no interval -> UNK


def _module(tmp_path, **kwargs):
    options = dict(root=tmp_path / "raw", cache_dir=tmp_path / "cache", speakers=[2, 4], batch_size=2,
                   audio_encoder=FrameEnergy(), synthesize_if_missing=False) | kwargs
    return BeatDataModule(**options)


def test_face_dims_52_and_corrected_norm(tmp_path):
    write_corpus(tmp_path / "raw", STEMS, seconds=3.0)
    module = _module(tmp_path, face_dims=52, norm="corrected")
    module.setup("fit")
    assert module.face_names[-1] == "tongueOut" and module.stats.mode == "corrected"
    assert next(iter(module.train_dataloader()))["face"].shape == (2, 34, 52)
    assert module.audio_dim == 1 and module.speaker_ids == [2, 4]


def test_missing_root_is_an_error_or_synthesised(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match="raw does not exist.*synthesize_if_missing: true"):
        _module(tmp_path).prepare_data()
    calls = []

    def fake_synthesize(out, minutes, seed, progress):
        calls.append((out, minutes, seed, progress))
        return write_corpus(out, STEMS, seconds=3.0)

    monkeypatch.setattr(prepare_module, "synthesize", fake_synthesize)
    module = _module(tmp_path, synthesize_if_missing=True, synth_minutes=0.5, seed=3)
    module.prepare_data()
    module.setup("fit")
    assert calls == [(tmp_path / "raw", 0.5, 3, True)] and len(module.train_dataloader().dataset) > 0


def test_bad_face_file_stops_or_is_skipped(tmp_path):
    write_corpus(tmp_path / "raw", STEMS, seconds=3.0)
    path = tmp_path / "raw" / "4" / "4_lawrence_0_10_10.json"
    data = json.loads(path.read_text())
    data["frames"][5]["weights"] = data["frames"][5]["weights"][:40]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"4_lawrence_0_10_10\.json: frame 5 has 40 weights, expected 52"):
        _module(tmp_path).prepare_data()
    module = _module(tmp_path, skip_bad=True)
    with pytest.warns(UserWarning, match=r"(?s)skipped 1 bad file.*4_lawrence_0_10_10\.json: frame 5"):
        module.prepare_data()
    module.setup("fit")
    assert {w.item() for w in module.train_dataloader().dataset.index[:, 0]} == {0}  # only speaker 2's train take


def test_official_norm_refuses_constant_channels(tmp_path):
    write_corpus(tmp_path / "raw", STEMS, seconds=3.0)
    for json_path in (tmp_path / "raw").glob("*/*.json"):
        data = json.loads(json_path.read_text())
        for frame in data["frames"]:
            frame["weights"][3] = 0.5
        json_path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"std 0 at \{'face': \[3\]\}.*norm: corrected"):
        _module(tmp_path).setup("fit")
    _module(tmp_path, norm="corrected").setup("fit")


def test_yaml_config_builds_the_module_with_an_encoder(tmp_path):
    from jsonargparse import ArgumentParser

    config = tmp_path / "data.yaml"
    config.write_text(f"data:\n  root: {tmp_path / 'raw'}\n  max_files: 2\n  norm: corrected\n  audio_encoder:\n"
                      "    class_path: hipkit.audio.librosa_features.LibrosaFeatures\n"
                      "    init_args:\n      n_mfcc: 8\n      prosody: false\n")
    parser = ArgumentParser()
    parser.add_argument("--config", action="config")
    parser.add_class_arguments(BeatDataModule, "data")
    module = parser.instantiate(parser.parse_args(["--config", str(config)])).data
    assert module.root == tmp_path / "raw" and module.max_files == 2 and module.norm == "corrected"
    assert module.audio_dim == 24 and module.face_dims == 51 and module.speaker_ids == [2, 4, 6, 8]


def test_word_vectors_default_to_the_corpus_file_or_an_explicit_one(embedded, tmp_path):
    assert embedded.word_vectors == embedded.root / "word_vectors.vec" and embedded.word_vectors.is_file()
    explicit = tmp_path / "crawl.vec"
    explicit.write_text("1 3\nhello 1 2 3\n")
    assert BeatDataModule(root=tmp_path / "none", word_vectors=explicit).word_vectors == explicit
    assert BeatDataModule(root=tmp_path / "none").word_vectors is None
    with pytest.raises(FileNotFoundError, match="missing.vec not found"):
        BeatDataModule(root=embedded.root, word_vectors=tmp_path / "missing.vec").word_vectors


def test_an_embedded_corpus_is_completed_or_refused_by_prepare(tmp_path):
    from hipkit.data.prepare import ensure_corpus

    root = synthesize(tmp_path / "corpus", minutes=0.3, seed=0, progress=False)
    vectors = root / "word_vectors.vec"
    content = vectors.read_bytes()
    vectors.unlink()  # what an earlier hipkit wrote
    ensure_corpus(root, synthesize_if_missing=False, synth_minutes=0.3, seed=0)
    assert not vectors.exists()  # told not to synthesise: left as found
    ensure_corpus(root, synthesize_if_missing=True, synth_minutes=0.3, seed=0)
    assert vectors.read_bytes() == content
    with pytest.raises(FileExistsError, match="already holds a synthetic corpus made with"):
        ensure_corpus(root, synthesize_if_missing=True, synth_minutes=0.5, seed=0)  # not silently the old one
