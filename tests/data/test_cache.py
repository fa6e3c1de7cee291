"""Preprocessing cache: reuse without re-parsing, new key on a changed setting, atomic entries, resume, skip_bad."""
import json
import os

import numpy as np
import pytest
from beat_fixture_files import FrameEnergy, write_corpus, write_take

import hipkit.data.cache as cache_module
import hipkit.data.prepare as prepare_module
from hipkit.data.prepare import prepare

STEMS = ["2_scott_0_9_9", "2_scott_0_57_57", "2_scott_0_1_1"]


@pytest.fixture
def corpus(tmp_path):
    return write_corpus(tmp_path / "raw", STEMS, seconds=3.0)


@pytest.fixture
def counted(monkeypatch):
    """Count calls of the per-file preprocessing."""
    calls = []
    real = prepare_module.preprocess
    monkeypatch.setattr(prepare_module, "preprocess", lambda file, enc: calls.append(file.stem) or real(file, enc))
    return calls


def _run(corpus, tmp_path, encoder=None, **kwargs):
    return prepare(corpus, tmp_path / "cache", [2], encoder or FrameEnergy(), synthesize_if_missing=False,
                   progress=False, **kwargs)


def test_rerun_reuses_entries_without_parsing(corpus, tmp_path, counted):
    first = _run(corpus, tmp_path)
    assert sorted(counted) == sorted(STEMS)
    mtimes = {t.path: t.path.stat().st_mtime_ns for t in first.takes}
    second = _run(corpus, tmp_path)
    assert len(counted) == 3  # nothing re-parsed
    assert {t.path: t.path.stat().st_mtime_ns for t in second.takes} == mtimes
    assert {t.split for t in second.takes} == {"train", "val", "test"}
    manifest = json.loads((first.cache.dir / "manifest.json").read_text())
    assert sorted(e["file"] for e in manifest["entries"]) == sorted(p.name for p in mtimes)


def test_changed_setting_gives_a_new_cache_folder(corpus, tmp_path, counted):
    first = _run(corpus, tmp_path)
    second = _run(corpus, tmp_path, FrameEnergy(scale=2.0))
    assert first.cache.dir != second.cache.dir and len(counted) == 6
    assert json.loads((second.cache.dir / "settings.json").read_text())["audio_encoder"]["scale"] == 2.0
    a = cache_module.PreprocessCache.load(first.takes[0].path)["audio_features"]
    b = cache_module.PreprocessCache.load(second.takes[0].path)["audio_features"]
    np.testing.assert_allclose(b, 2 * a, rtol=1e-6)


def test_touched_source_file_is_preprocessed_again(corpus, tmp_path, counted):
    _run(corpus, tmp_path)
    wav = corpus / "2" / f"{STEMS[1]}.wav"
    os.utime(wav, ns=(wav.stat().st_atime_ns, wav.stat().st_mtime_ns + 10**9))
    _run(corpus, tmp_path)
    assert counted[3:] == [STEMS[1]]


def test_interrupted_write_leaves_no_partial_entry(corpus, tmp_path, counted, monkeypatch):
    real_savez = np.savez

    def crash_midway(handle, **arrays):
        real_savez(handle, **{k: arrays[k] for k in list(arrays)[:3]})  # half an entry reaches the disk...
        raise KeyboardInterrupt  # ...then the run is killed

    monkeypatch.setattr(cache_module.np, "savez", crash_midway)
    with pytest.raises(KeyboardInterrupt):
        _run(corpus, tmp_path)
    folder = next((tmp_path / "cache").iterdir())
    assert sorted(p.name for p in folder.iterdir()) == ["settings.json"]  # no entry, no temp file, no manifest
    monkeypatch.setattr(cache_module.np, "savez", real_savez)
    assert len(_run(corpus, tmp_path).takes) == 3


def test_crash_after_some_takes_resumes_with_the_rest(corpus, tmp_path, monkeypatch):
    done = []
    real = prepare_module.preprocess

    def dies_on_the_second(file, encoder):
        if len(done) == 1:
            raise KeyboardInterrupt
        done.append(file.stem)
        return real(file, encoder)

    monkeypatch.setattr(prepare_module, "preprocess", dies_on_the_second)
    with pytest.raises(KeyboardInterrupt):
        _run(corpus, tmp_path)
    monkeypatch.setattr(prepare_module, "preprocess", lambda f, e: done.append(f.stem) or real(f, e))
    _run(corpus, tmp_path)
    assert done[0] not in done[1:] and sorted(done) == sorted(STEMS)


def test_bad_file_stops_or_is_skipped_and_reported(corpus, tmp_path):
    wav = corpus / "2" / f"{STEMS[0]}.wav"
    wav.write_bytes(wav.read_bytes()[:2000])
    with pytest.raises(ValueError, match=rf"{STEMS[0]}\.wav: truncated WAV"):
        _run(corpus, tmp_path)
    write_take(corpus / "2", "2_scott_0_10_10", 3.0)
    (corpus / "2" / "2_scott_0_10_10.TextGrid").unlink()
    with pytest.warns(UserWarning, match="skipped 2 bad file"):
        result = _run(corpus, tmp_path, skip_bad=True)
    assert sorted(t.stem for t in result.takes) == sorted(STEMS[1:])
    assert "truncated WAV" in result.skipped[STEMS[0]]
    assert "missing companion" in result.skipped["2_scott_0_10_10"]
    manifest = json.loads((result.cache.dir / "manifest.json").read_text())
    assert set(manifest["skipped"]) == {STEMS[0], "2_scott_0_10_10"}


def test_max_files_keeps_the_first_takes_of_each_split(tmp_path):
    corpus = write_corpus(tmp_path / "raw", STEMS + ["2_scott_0_10_10", "2_scott_0_2_2"], seconds=2.0)
    result = _run(corpus, tmp_path, max_files=1)
    assert sorted(t.stem for t in result.takes) == sorted(STEMS)
