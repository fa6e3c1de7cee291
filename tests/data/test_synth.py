"""The embedded corpus: BEAT v1 layout and formats, split coverage, and the structure the models rely on."""
from __future__ import annotations

import functools
import json
import re
from pathlib import Path

import numpy as np
import pybvh
import pytest
import soundfile

from hipkit.data.bvh import read_bvh
from hipkit.data.skeleton import JOINT_INDEX, JOINTS, ROTATION_COLUMN
from hipkit.data.synth import DEFAULT_MINUTES, MANIFEST, VERSION, WORD_VECTORS, synthesize, take_streams
from hipkit.data.synth import motion as synth_motion
from hipkit.data.synth import properties, speech, styles, takes, timeline

TINY = 0.3  # minutes: 3 takes per speaker, 4 s each
NAMES = {2: "scott", 4: "lawrence", 6: "carla", 8: "catherine"}
EXTENSIONS = {".bvh", ".json", ".wav", ".TextGrid", ".csv", ".txt"}
STEM = re.compile(r"^(\d+)_([a-z]+)_([01])_(\d+)_(\d+)$")
SEMANTIC_CODES = {"01_beat", "02_deictic_l", "03_deictic_m", "04_deictic_h", "05_iconic_l", "06_iconic_m",
                  "07_iconic_h", "08_metaphoric_l", "09_metaphoric_m", "10_metaphoric_h"}


def split_by_rule(kind: int, take: int) -> str:
    """docs/FORMATS.md 5.2, written out from its table."""
    if kind == 1:
        return {1: "test", 12: "val"}.get(take, "train")
    if take in set(range(1, 9)) | {65, 73, 81, 87, 95, 103, 111}:
        return "test"
    if take in set(range(57, 65)) | {72, 80, 86, 94, 102, 110, 118}:
        return "val"
    return "train"


def emotion_by_rule(kind: int, take: int) -> int:
    """docs/FORMATS.md 1.1: 0-64 neutral, 65-72 happiness, 73-80 anger, ... 111-118 disgust."""
    bounds = [64, 72, 80, 86, 94, 102, 110, 118]
    return 0 if kind == 1 else next(i for i, b in enumerate(bounds) if take <= b)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    return synthesize(tmp_path_factory.mktemp("synth") / "beat", minutes=TINY, seed=0, progress=False)


def stems(root: Path) -> list[Path]:
    return sorted(p.with_suffix("") for p in root.glob("*/*.wav"))


def read_words(path: Path) -> tuple[str, list[tuple[float, float, str]]]:
    text = path.read_text()
    tier = re.search(r'class = "IntervalTier" \n\s+name = "(.*)"', text).group(1)
    intervals = re.findall(r'xmin = ([\d.]+) \n\s+xmax = ([\d.]+) \n\s+text = "(.*)"', text)
    return tier, [(float(a), float(b), word) for a, b, word in intervals]


@functools.lru_cache(maxsize=None)
def world_positions(bvh: Path) -> np.ndarray:
    """(F, 75, 3) joint positions by pybvh's forward kinematics (an implementation independent of hipkit's)."""
    return pybvh.read_bvh_file(bvh, world_up="+y").joint_positions()


def face_weights(base: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    face = json.loads(base.with_suffix(".json").read_text())
    return (face["names"], np.array([f["time"] for f in face["frames"]]),
            np.array([f["weights"] for f in face["frames"]]))


def test_layout_follows_beat_naming(corpus):
    files = [p for p in corpus.rglob("*") if p.is_file() and p.name not in (MANIFEST, WORD_VECTORS)]
    assert {p.parent.name for p in files} == {"2", "4", "6", "8"}
    by_stem: dict[Path, set[str]] = {}
    for path in files:
        match = STEM.match(path.stem)
        assert match, path.name
        speaker, name, _, a, b = match.groups()
        assert path.parent.name == speaker and NAMES[int(speaker)] == name and a == b
        by_stem.setdefault(path.with_suffix(""), set()).add(path.suffix)
    assert all(exts == EXTENSIONS for exts in by_stem.values())
    assert len(by_stem) == 12


def test_word_vectors_load_as_fasttext_and_cluster_by_gesture_class(corpus):
    from hipkit.audio.text import Vocabulary, read_fasttext_vectors
    from hipkit.data.synth.word_vectors import word_classes

    classes = word_classes()
    vocab = Vocabulary.build([[w for words in classes.values() for w in words]])
    found = read_fasttext_vectors(corpus / WORD_VECTORS, vocab, 300)
    assert len(found) == len(vocab) - 4 == 382  # every word but the 4 specials
    vector = {vocab.word(i): v / v.norm() for i, v in found.items()}
    for name, words in classes.items():
        other = next(w for n, ws in classes.items() if n != name for w in ws)
        within = float(vector[words[0]] @ vector[words[1]])
        across = float(vector[words[0]] @ vector[other])
        assert 0.5 < within < 0.8 and abs(across) < 0.25, name  # 0.64 expected within, ~0 across


def test_tiny_corpus_has_every_split(corpus):
    splits = [split_by_rule(int(s.name.split("_")[2]), int(s.name.split("_")[3])) for s in stems(corpus)]
    assert {split: splits.count(split) for split in ("train", "val", "test")} == {"train": 4, "val": 4, "test": 4}
    manifest = json.loads((corpus / MANIFEST).read_text())
    assert [t["split"] for t in manifest["takes"]] == [split_by_rule(int(t["stem"].split("_")[2]),
                                                                     int(t["stem"].split("_")[3]))
                                                       for t in manifest["takes"]]


def test_default_plan_splits_emotions_and_size():
    plans = takes.plan_corpus(DEFAULT_MINUTES)
    splits = [split_by_rule(p.kind, p.take) for p in plans]
    assert {s: splits.count(s) for s in ("train", "val", "test")} == {"train": 44, "val": 12, "test": 32}
    for split in ("train", "test"):
        assert {emotion_by_rule(p.kind, p.take) for p, s in zip(plans, splits) if s == split} == set(range(8))
    assert {p.kind for p in plans if split_by_rule(p.kind, p.take) == "train"} == {0, 1}
    assert abs(sum(p.duration for p in plans) / 60 - DEFAULT_MINUTES) < 0.2
    assert len({(p.speaker, p.kind, p.take) for p in plans}) == len(plans)


def test_emotion_csv_score_is_the_take_class(corpus):
    for base in stems(corpus):
        _, _, kind, take, _ = base.name.split("_")
        name, start, end, duration, score = base.with_suffix(".csv").read_text().strip().split(",")
        assert int(score) == emotion_by_rule(int(kind), int(take)) and name == styles.EMOTIONS[int(score)]
        assert float(start) == 0.0 and float(end) == float(duration) == 4.0
    assert [styles.emotion_of_take(0, k) for k in (1, 64, 65, 72, 73, 86, 87, 111, 118)] == [0, 0, 1, 1, 2, 3, 4, 7, 7]
    with pytest.raises(ValueError, match="1..118"):
        styles.emotion_of_take(0, 119)


def test_bvh_is_beat_format(corpus):
    base = stems(corpus)[0]
    motion = read_bvh(base.with_suffix(".bvh"))
    assert motion.skeleton.names == JOINTS and motion.skeleton.num_channels == 228
    assert motion.header_lines == 431 and motion.frame_time == pytest.approx(1 / 120)
    assert motion.motion.shape == (4 * 120, 228) and np.allclose(motion.motion[0, :3], 0)
    assert np.abs(np.diff(motion.motion[:, 3:], axis=0)).max() < 5.0  # smooth at 120 fps: < 5 deg per frame
    positions = world_positions(base.with_suffix(".bvh"))
    x, y = ({name: positions[0, i, axis] for i, name in enumerate(JOINTS)} for axis in (0, 1))
    assert y["RightToeBase"] < y["RightLeg"] < y["RightHand"] < y["Hips"] < y["RightArm"] < y["Head"]
    assert x["RightHand"] < 0 < x["LeftHand"]  # faces +Z, right side at -X


def test_face_json_and_wav(corpus):
    for base in stems(corpus):
        names, times, weights = face_weights(base)
        assert len(names) == 52 and names[0] == "eyeBlinkLeft" and names[-1] == "tongueOut" and "jawOpen" in names
        assert weights.shape == (240, 52) and np.allclose(times, np.arange(240) / 60, atol=1e-6)
        assert weights.min() >= 0 and weights.max() <= 1
        info = soundfile.info(base.with_suffix(".wav"))
        assert (info.samplerate, info.channels, info.subtype, info.frames) == (16000, 1, "PCM_16", 64000)


def test_textgrid_words_tile_the_audio_and_hold_the_energy(corpus):
    inside, outside = [], []
    for base in stems(corpus):
        tier, intervals = read_words(base.with_suffix(".TextGrid"))
        audio, rate = soundfile.read(base.with_suffix(".wav"))
        assert tier == "words" and intervals[0][0] == 0.0 and intervals[-1][1] == len(audio) / rate
        assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(intervals, intervals[1:]))
        assert any(word for _, _, word in intervals) and any(not word for _, _, word in intervals)
        for start, end, word in intervals:
            (inside if word else outside).append(audio[int(start * rate):int(end * rate)] ** 2)
    assert np.mean(np.concatenate(inside)) > 30 * np.mean(np.concatenate(outside))


def test_jaw_follows_the_audio_envelope(corpus):
    for base in stems(corpus):
        names, _, weights = face_weights(base)
        audio, rate = soundfile.read(base.with_suffix(".wav"))
        edges = np.round(np.arange(len(weights)) * rate / 60).astype(int)  # first sample of each face frame
        rms = np.sqrt(np.add.reduceat(audio**2, edges) / np.diff(edges, append=len(audio)))
        assert np.corrcoef(weights[:, names.index("jawOpen")], rms)[0, 1] > 0.7, base.name


def test_semantic_txt_lines(corpus):
    codes = set()
    for base in stems(corpus):
        for line in base.with_suffix(".txt").read_text().splitlines():
            code, start, end, duration, score, keyword = line.split("\t")
            assert code in SEMANTIC_CODES and keyword
            assert 0 <= float(start) < float(end) <= 4.0 and float(duration) == pytest.approx(
                float(end) - float(start), abs=2e-3) and 0 < float(score) <= 1
            codes.add(code)
    assert "01_beat" in codes


def test_wrist_speed_peaks_at_stressed_syllable_onsets(corpus):
    """Local speed maximum of the stroking wrist within +-0.25 s of each beat is at its onset far more than chance."""
    rng = np.random.default_rng(0)
    hits, chance = [], []
    for base in stems(corpus):
        speaker = styles.SPEAKER_STYLES[int(base.name.split("_")[0])]
        wrist = world_positions(base.with_suffix(".bvh"))[:, JOINTS.index(f"{speaker.dominant_hand}Hand")]
        speed = np.linalg.norm(np.gradient(wrist, axis=0), axis=1) * 120
        onsets = [float(l.split("\t")[1]) + 0.2 for l in base.with_suffix(".txt").read_text().splitlines()
                  if l.startswith("01_beat") and float(l.split("\t")[1]) > 0]
        for centre in onsets + list(rng.uniform(0.3, 3.7, 20)):
            i = int(round(centre * 120))
            if 30 <= i < len(speed) - 30:
                (hits if centre in onsets else chance).append(abs(np.argmax(speed[i - 30:i + 31]) - 30) <= 6)
    assert len(hits) >= 5
    assert np.mean(hits) > 0.6 and np.mean(hits) > np.mean(chance) + 0.3


def test_dominant_hand_moves_more(corpus):
    """Carla gestures with the left hand, the other three speakers with the right."""
    for speaker in NAMES:
        path = {"Right": 0.0, "Left": 0.0}
        for base in (b for b in stems(corpus) if b.parent.name == str(speaker)):
            positions = world_positions(base.with_suffix(".bvh"))
            for side in path:
                path[side] += np.linalg.norm(np.diff(positions[:, JOINTS.index(f"{side}Hand")], axis=0), axis=1).sum()
        dominant = max(path, key=path.get)
        assert dominant == ("Left" if speaker == 6 else "Right") and path[dominant] > 1.25 * min(path.values())


def test_emotion_modulates_pitch_and_energy():
    """Same speaker and words: happiness is higher (about +4 semitones) and louder than sadness."""
    import librosa

    speaker = styles.SPEAKER_STYLES[2]
    line = timeline.make_timeline(np.random.default_rng(0), 6.0, speaker, styles.EMOTION_STYLES[0], False)
    measured = {}
    for emotion in (1, 3):
        audio = speech.synthesize_speech(np.random.default_rng(1), line, speaker, styles.EMOTION_STYLES[emotion])
        f0, voiced, _ = librosa.pyin(audio, fmin=60, fmax=400, sr=speech.SAMPLE_RATE, frame_length=1024)
        measured[emotion] = (np.nanmedian(f0[voiced]), np.sqrt(np.mean(audio**2)))
    semitones = 12 * np.log2(measured[1][0] / measured[3][0])
    assert 2.5 < semitones < 6.0 and measured[1][1] > 1.3 * measured[3][1]


def test_brow_raises_go_with_head_nods(corpus):
    """Face carries body information: browInnerUp and the neck's forward rotation share the emphasis pulses."""
    correlations = []
    for base in stems(corpus):
        names, _, weights = face_weights(base)
        neck_x = read_bvh(base.with_suffix(".bvh")).motion[::2, ROTATION_COLUMN[JOINT_INDEX["Neck"]] + 1]
        brow = weights[:, names.index("browInnerUp")]
        if brow.std() > 0.02:
            correlations.append(np.corrcoef(brow, neck_x)[0, 1])
    assert len(correlations) >= 4 and np.median(correlations) > 0.5


@functools.lru_cache(maxsize=None)
def in_memory_takes(minutes: float = 20.0) -> tuple:
    """(plan, timeline, audio, motion rows) of every take of a corpus of ``minutes``, synthesised without files."""
    out = []
    for plan in takes.plan_corpus(minutes):
        speaker, emotion = styles.SPEAKER_STYLES[plan.speaker], styles.EMOTION_STYLES[plan.emotion]
        streams = take_streams(plan, 0)
        line = timeline.make_timeline(streams[0], plan.duration, speaker, emotion, conversation=plan.kind == 1)
        audio = speech.synthesize_speech(streams[1], line, speaker, emotion)
        out.append((plan, line, audio, synth_motion.synthesize_motion(streams[2], line, plan.speaker, speaker,
                                                                       emotion)))
    return tuple(out)


def dominant(plan) -> str:
    return styles.SPEAKER_STYLES[plan.speaker].dominant_hand


def test_rhythm_and_phrase_phases_follow_the_timeline():
    line = timeline.make_timeline(np.random.default_rng(0), 12.0, styles.SPEAKER_STYLES[2], styles.EMOTION_STYLES[0],
                                  False)
    stressed = line.syl_start[line.syl_stressed]
    assert np.allclose(line.beat_phase(stressed), np.arange(len(stressed)))  # one cycle per stressed syllable
    middle = (stressed[1] + stressed[2]) / 2
    assert line.beat_phase(np.array([middle]))[0] == pytest.approx(1.5)
    (start, end), (next_start, _) = line.phrases[0], line.phrases[1]
    assert np.allclose(line.phrase_phase(np.array([start, (start + end) / 2, end, (end + next_start) / 2])),
                       [0.0, 0.5, 1.0, 1.0])  # one cycle per phrase, held in the pause
    times = np.arange(0, 14.0, 1 / 120)  # past the file's 12 s: no syllables there
    loud = line.loudness(times)
    assert loud[times > 12.5].max() < 1e-6 and loud.max() > 0.5


def test_arms_rest_or_hold_in_pauses():
    """Generator version 2 moved the arms as fast in pauses as in words (ratio 0.82-1.08)."""
    ratios = [properties.speech_pause_speed_ratio(properties.arm_speed(rows, dominant(plan)),
                                                  [(start, end, word) for word, start, end in line.words])
              for plan, line, _, rows in in_memory_takes()]
    assert np.median(ratios) > 1.6 and np.mean(np.array(ratios) > 1.0) > 0.9


def test_arm_speed_follows_the_audio_energy():
    """Correlation at 1 s smoothing with the take's own audio, against the next take's (same length)."""
    data = in_memory_takes()
    own, other = [], []
    for i, (plan, _, audio, rows) in enumerate(data):
        speed = properties.arm_speed(rows, dominant(plan))
        own.append(properties.energy_correlation(speed, audio, speech.SAMPLE_RATE))
        other.append(properties.energy_correlation(speed, data[(i + 1) % len(data)][2], speech.SAMPLE_RATE))
    assert np.median(own) > 0.45 and np.median(own) > np.median(other) + 0.35


def test_phase_parameters_are_predictable_from_the_own_audio_only():
    """A ridge regression on windowed audio features predicts the held-out forearm's window amplitude and phase
    from the take's own audio, not from another take's (every other pairing of the test takes)."""
    def pairs(split: str, shift: int = 0) -> list:
        chosen = [(plan, audio, rows) for plan, _, audio, rows in in_memory_takes() if plan.split == split]
        return [(properties.forearm_velocity(rows, dominant(plan)),
                 properties.audio_features(chosen[(i + shift) % len(chosen)][1], speech.SAMPLE_RATE,
                                           len(rows) // 8))
                for i, (plan, _, rows) in enumerate(chosen)]

    train = pairs("train")
    own = properties.phase_oracle(train, pairs("test"))
    others = [properties.phase_oracle(train, pairs("test", shift)) for shift in (1, 2, 3)]
    for key, margin in (("A", 0.1), ("S", 0.06)):
        assert own[key] > max(o[key] for o in others) + margin, (key, own, others)


def test_phase_parameters_of_a_known_window():
    t = np.arange(properties.WINDOW)
    window = 2.0 * np.sin(2 * np.pi * 3 * (t - 16) / properties.WINDOW + np.pi / 2)[None]  # bin 3, cos at the centre
    amplitude, frequency, phase, bins = properties.phase_parameters(window)
    assert amplitude[0] == pytest.approx(2.0, rel=1e-6) and frequency[0] == pytest.approx(3 * 15 / 33)
    assert bins[0] == 2 and phase[0] == pytest.approx(0.0, abs=1e-9)


def test_one_to_many_choices_hold_a_share_of_the_arm_variance():
    """Redraws of the motion of one speech timeline differ (hands, shapes, sizes, holds) but share most variance."""
    shares = []
    for plan, line, _, _ in in_memory_takes()[:8]:
        speaker, emotion = styles.SPEAKER_STYLES[plan.speaker], styles.EMOTION_STYLES[plan.emotion]
        streams = take_streams(plan, 0, 7)
        draws = np.stack([synth_motion.synthesize_motion(streams[k], line, plan.speaker, speaker, emotion)
                          for k in (2, 4, 5, 6)])
        shares.append(properties.choice_share(draws, speaker.dominant_hand))
    assert 0.05 < np.mean(shares) < 0.4


def test_deterministic_rerun_and_seed(corpus, tmp_path):
    again = synthesize(tmp_path / "same", minutes=TINY, seed=0, progress=False)
    other = synthesize(tmp_path / "other", minutes=TINY, seed=1, progress=False)
    for base in stems(corpus):
        relative = base.relative_to(corpus)
        for ext in EXTENSIONS:
            assert (again / relative).with_suffix(ext).read_bytes() == base.with_suffix(ext).read_bytes()
        assert (other / relative).with_suffix(".wav").read_bytes() != base.with_suffix(".wav").read_bytes()
        assert (other / relative).with_suffix(".bvh").read_bytes() != base.with_suffix(".bvh").read_bytes()
    before = {p: p.stat().st_mtime_ns for p in again.rglob("*")}
    assert synthesize(again, minutes=TINY, seed=0, progress=False) == again
    assert {p: p.stat().st_mtime_ns for p in again.rglob("*")} == before  # complete corpus: nothing rewritten
    with pytest.raises(FileExistsError, match="seed"):
        synthesize(again, minutes=TINY, seed=3, progress=False)
    manifest = json.loads((again / MANIFEST).read_text())
    (again / MANIFEST).write_text(json.dumps({**manifest, "version": VERSION - 1}))  # an older generator's corpus
    bvh = next(again.rglob("*.bvh"))
    bvh.write_text("written by the older generator")
    synthesize(again, minutes=TINY, seed=0, progress=False)
    assert json.loads((again / MANIFEST).read_text())["version"] == VERSION
    assert bvh.read_bytes() == (corpus / bvh.relative_to(again)).read_bytes()  # regenerated, not kept
    with pytest.raises(ValueError, match="minutes must be > 0"):
        takes.plan_corpus(0)


def test_older_generator_corpus_of_another_size_is_regenerated(corpus, tmp_path):
    """An embedded corpus written by an older generator (here: another size, a take the new plan lacks) is
    replaced in place, its stale takes deleted; a current corpus of another size is still refused."""
    old = synthesize(tmp_path / "old", minutes=TINY, seed=0, progress=False)
    stale = old / "2" / "2_scott_0_99_99.bvh"
    stale.write_text("a take of the older plan")
    manifest = json.loads((old / MANIFEST).read_text())
    files = manifest["files"] + ["2/2_scott_0_99_99.bvh"]
    (old / MANIFEST).write_text(json.dumps({**manifest, "version": VERSION - 1, "minutes": 28.0, "files": files}))
    synthesize(old, minutes=TINY, seed=0, progress=False)
    assert not stale.exists() and json.loads((old / MANIFEST).read_text())["version"] == VERSION
    for base in stems(corpus):
        assert (old / base.relative_to(corpus)).with_suffix(".bvh").read_bytes() == base.with_suffix(".bvh").read_bytes()
    with pytest.raises(FileExistsError, match="minutes"):
        synthesize(old, minutes=2 * TINY, seed=0, progress=False)


def test_a_rerun_after_a_kill_removes_the_killed_runs_temp_files(corpus, tmp_path):
    """kill -9 mid-write leaves ``atomic_path`` temp files and no manifest: the rerun deletes the temps and
    completes byte-identical."""
    killed = synthesize(tmp_path / "killed", minutes=TINY, seed=0, progress=False)
    (killed / MANIFEST).unlink()  # written last: the kill came before it
    temps = [killed / "2" / ".2_scott_0_3_3.wav.k1ll3d.tmp", killed / f".{MANIFEST}.x9y8z7.tmp"]
    for temp in temps:
        temp.write_bytes(b"half written")
    synthesize(killed, minutes=TINY, seed=0, progress=False)
    assert not any(temp.exists() for temp in temps)
    files = sorted(p.relative_to(corpus) for p in corpus.rglob("*") if p.is_file())
    assert sorted(p.relative_to(killed) for p in killed.rglob("*") if p.is_file()) == files
    assert all((killed / f).read_bytes() == (corpus / f).read_bytes() for f in files)
