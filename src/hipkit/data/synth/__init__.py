"""The embedded corpus: a small synthetic BEAT v1 (English, speakers 2, 4, 6, 8) in BEAT's exact on-disk format.

``synthesize(out, minutes=28.0, seed=0, progress=True) -> out`` writes
``<out>/<speaker_id>/<spk>_<name>_<type>_<take>_<take>.{bvh,json,wav,TextGrid,csv,txt}`` and, last,
``<out>/synth.json`` (generator version, seed, minutes, file list). Every file is written atomically; a rerun
first deletes the temp files a killed run left (``hipkit.atomic.remove_leftovers``). A rerun into a folder whose
manifest matches does nothing (if files are missing, all are rewritten); a corpus of an older generator version is
regenerated in place whatever its size or seed (its files that the new plan lacks are deleted); a folder holding a
current corpus of another size or seed is refused.
Same seed -> byte-identical files.

Generative process (per file; every random draw comes from ``SeedSequence([seed, speaker, type, take])``):

1. **Takes** (``takes``): per speaker a fixed pool of speech takes ``0_k`` and conversation takes ``1_k`` chosen
   under BEAT's split rule (test / val / train) so every split and all 8 emotions appear; the take index sets the
   emotion as in BEAT (0-64 neutral, 65-72 happiness, ... 111-118 disgust; conversations neutral). All files of a
   corpus share one length: total minutes / file count (default 35.2 min -> 88 files of 24 s: 44 train, 12 val,
   32 test).
2. **Speech timeline** (``timeline``, ``lexicon``): phrases of 3-10 words from a 382-word vocabulary (function
   words, content words, deictic / iconic / metaphoric keywords), split into syllables with lexical stress,
   separated by pauses; per syllable a vowel, an onset consonant, loudness and pitch-accent strength. Speaker
   (tempo, pauses) and emotion (rate) shape the timing. The word intervals are exactly the TextGrid.
3. **Audio** (``speech``): source-filter synthesis at 16 kHz: a sawtooth voice at a pitch contour (speaker f0 and
   range, emotion shift / range, phrase declination, accent bumps, jitter), loudness envelopes per vowel, three
   formant resonators per vowel, noise for fricatives and plosive bursts, a -54 dB floor in pauses.
4. **Gesture events** (``timeline``): keywords get keyword gestures over the word (semantic TXT codes 02-10 with a
   level l/m/h); other pitch accents get beat strokes (``01_beat``) at the speaker's beat rate; strong accents are
   emphasis events shared by face (brow raise) and body (nod, torso lean).
5. **Motion** (``motion``, ``gestures``, ``rest_pose``), 120 fps, 75 joints / 228 channels, degrees: rest vs.
   speaking posture by speech activity (retract in long pauses, hold in short ones) + emotion posture; a periodic
   part locked to the speech (an arm rhythm with one cycle per stressed syllable and loudness- and arousal-driven
   amplitude, torso sway with one cycle per phrase, a small free-running idle sway); a non-periodic part (beat
   strokes whose wrist speed peaks at the stressed-syllable onset, point / shape / open-palm keyword gestures,
   emphasis nods); one-to-many choices from the motion stream (hands, shape variant, size, hold); fingers curling
   with the hand gesture; low-passed noise.
6. **Face** (``face``), 60 fps, 52 ARKit shapes: jaw / lips follow the syllable envelope and vowel shape (lip
   sync), plosive closures, blinks, gaze wander, brow raises on emphasis events, emotion baseline expressions.
7. **Annotations** (``writers``): emotion CSV (one interval, score = class), semantic TXT (gesture intervals and
   codes), TextGrid (word tier).
8. **Word vectors** (``word_vectors``): ``<out>/word_vectors.vec``, fastText-format 300-d vectors of the vocabulary
   whose words cluster by class (function, content, deictic, iconic, metaphoric), the stand-in for fastText.

Speaker styles (``styles``): voice pitch and range, tempo, loudness, formant scale, body size, dominant hand, idle
sway frequency, gesture size, beat rate, facial expressiveness, pause length. Emotion styles modulate voice
(pitch, range, energy, rate), motion (energy, speed, posture, tremor) and face (baseline blendshapes).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hipkit.atomic import atomic_write_text, remove_leftovers
from hipkit.data.bvh import write_bvh

from .face import ARKIT_NAMES, synthesize_face
from .face import FPS as FACE_FPS
from .motion import FPS as MOTION_FPS
from .motion import synthesize_motion
from .rest_pose import beat_skeleton
from .speech import SAMPLE_RATE, synthesize_speech
from .styles import EMOTION_STYLES, EMOTIONS, SPEAKER_STYLES
from .takes import TakePlan, plan_corpus
from .timeline import make_timeline
from .word_vectors import word_vectors
from .writers import (write_emotion_csv, write_face_json, write_semantic_txt, write_textgrid, write_wav,
                      write_word_vectors)

__all__ = ["DEFAULT_MINUTES", "EXTENSIONS", "MANIFEST", "VERSION", "WORD_VECTORS", "synthesize", "synthesize_take",
           "take_streams"]

VERSION = 3  # 2: a quarter of version 1's motion noise; 3: speech-gated, speech-locked, one-to-many motion
DEFAULT_MINUTES = 35.2  # 88 takes of 24 s: 44 train as at 28 minutes (docs/CORPUS.md), 32 test
MANIFEST = "synth.json"
WORD_VECTORS = "word_vectors.vec"
EXTENSIONS = (".bvh", ".json", ".wav", ".TextGrid", ".csv", ".txt")


def take_streams(plan: TakePlan, seed: int, count: int = 4) -> list[np.random.Generator]:
    """The take's independent random streams: 0 timeline, 1 audio, 2 motion, 3 face (``count`` > 4 adds more,
    the first four unchanged)."""
    return [np.random.default_rng(s) for s in
            np.random.SeedSequence([seed, plan.speaker, plan.kind, plan.take]).spawn(count)]


def synthesize_take(out: Path, plan: TakePlan, seed: int) -> None:
    """Write the six files of one take under ``out / <speaker>``."""
    speaker, emotion = SPEAKER_STYLES[plan.speaker], EMOTION_STYLES[plan.emotion]
    streams = take_streams(plan, seed)
    timeline = make_timeline(streams[0], plan.duration, speaker, emotion, conversation=plan.kind == 1)
    folder = out / str(plan.speaker)
    folder.mkdir(parents=True, exist_ok=True)
    base = folder / plan.stem
    write_wav(base.with_suffix(".wav"), synthesize_speech(streams[1], timeline, speaker, emotion), SAMPLE_RATE)
    motion = synthesize_motion(streams[2], timeline, plan.speaker, speaker, emotion)
    write_bvh(base.with_suffix(".bvh"), beat_skeleton(speaker.body_scale), motion, 1.0 / MOTION_FPS)
    face = synthesize_face(streams[3], timeline, speaker, emotion)
    write_face_json(base.with_suffix(".json"), ARKIT_NAMES, face, FACE_FPS)
    write_textgrid(base.with_suffix(".TextGrid"), timeline.words, timeline.duration)
    write_emotion_csv(base.with_suffix(".csv"), EMOTIONS[plan.emotion], plan.emotion, timeline.duration)
    write_semantic_txt(base.with_suffix(".txt"), timeline.gestures)


def synthesize(out: str | Path, minutes: float = DEFAULT_MINUTES, seed: int = 0, progress: bool = True) -> Path:
    """Synthesise the corpus (about ``minutes`` minutes of audio in total) into ``out``; returns ``out``."""
    out = Path(out)
    wanted = {"generator": "hipkit.data.synth", "version": VERSION, "seed": int(seed), "minutes": float(minutes)}
    plans = plan_corpus(minutes)
    files = [f"{p.speaker}/{p.stem}{ext}" for p in plans for ext in EXTENSIONS] + [WORD_VECTORS]
    manifest = out / MANIFEST
    for folder in [out, *(out / str(speaker) for speaker in sorted({p.speaker for p in plans}))]:
        remove_leftovers(folder)
    if manifest.exists():
        try:
            found = json.loads(manifest.read_text(encoding="utf-8"))
        except json.JSONDecodeError as error:
            raise ValueError(f"{manifest}: not valid JSON ({error}); delete it to resynthesise the corpus") from None
        older = found.get("generator") == wanted["generator"] and found.get("version") != VERSION
        if not older and any(found.get(key) != wanted[key] for key in ("generator", "seed", "minutes")):
            raise FileExistsError(f"{out} already holds a synthetic corpus made with "
                                  f"{ {k: found.get(k) for k in wanted} }, not {wanted}; choose another output "
                                  "folder or delete this one")
        if not older and all((out / name).is_file() for name in files):
            return out  # complete: nothing to do (a file deleted: rewrite them all)
        if older:
            if progress:
                print(f"{out}: synthetic corpus of generator version {found.get('version')}; regenerating it as "
                      f"version {VERSION}")
            for name in set(found.get("files", [])) - set(files):  # takes the new plan lacks (the older manifest
                # stays until the new one is written last, so an interrupted regeneration is redone)
                (out / name).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    for plan in tqdm(plans, desc="synthesising BEAT-format corpus", unit="take", disable=not progress):
        synthesize_take(out, plan, seed)
    write_word_vectors(out / WORD_VECTORS, word_vectors(seed))
    takes = [{"stem": p.stem, "speaker": p.speaker, "split": p.split, "emotion": p.emotion, "seconds": p.duration}
             for p in plans]
    atomic_write_text(manifest, json.dumps({**wanted, "takes": takes, "files": files}, indent=1) + "\n")
    return out
