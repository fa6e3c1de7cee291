"""Body and hand motion of one file: ``synthesize_motion(...) -> (F, 228)`` BVH channel rows at 120 fps.

Angles (degrees) are built per joint as (x, y, z) and written in the channel order of ``rest_pose``
(Hips: X/Y/Z position then Z, X, Y rotation; others Z, X, Y). The motion is a sum of:

1. **Posture**: a rest posture (arms hanging, elbows slightly bent, fingers relaxed) blended with a speaking
   posture (hands in front of the torso, the dominant hand higher) by the speech activity of the timeline
   (``Timeline.speaking``: hands reach gesture space 0.15 s before a phrase and leave it 0.15 s after, 0.5 s ramps),
   so the speaker retracts to rest in pauses longer than 1.3 s and holds in shorter ones; plus the emotion's posture
   offsets (``EmotionStyle``).
2. **Periodic part, locked to the speech**: the arms move with a rhythm whose phase is
   ``Timeline.beat_phase`` (one cycle per stressed syllable, so its rate tracks the local rate of stressed syllables
   and its phase locks to their onsets), 3 harmonics (1, 0.45, 0.2; the fundamental's phase 0 at each onset, the
   others' fixed per speaker), amplitude = the speaker's gesture size x the emotion's motion energy (arousal) x the
   syllable loudness (``Timeline.loudness``, 0 in pauses, so the rhythm stops when the speaker does). The torso,
   neck and hips sway and the root translates with ``Timeline.phrase_phase`` (one cycle per phrase, upright in the
   pauses). A small free-running part remains: an idle sway at the speaker's ``sway_frequency`` (drifting +-5 %,
   random phase) at ``IDLE_SHARE`` of the phrase sway.
3. **Non-periodic part**: beat strokes at the accents the timeline chose (``gestures.stroke_bump``: slow
   preparation, fast stroke, speed peak at the accented syllable onset), keyword gestures over the semantic intervals
   (``gestures.KEYWORD_POSES``), nods / torso leans on emphasis events (``Timeline.emphasis_curve``, the curve that
   raises the brows in the face).
4. **One-to-many choices**, drawn from the motion stream (so speech does not determine them; a redraw of the motion
   of the same timeline makes them again): which hands a gesture uses (beats: dominant 0.6, other 0.15, both 0.25;
   deictic: dominant 0.75, other 0.25; iconic and metaphoric: both 0.6, dominant 0.4), which of the two shapes of
   its kind (``BEAT_STROKES``, ``KEYWORD_POSES``), its size (log-normal, sigma 0.3) and how long a keyword gesture
   holds after its word (up to 0.5 s more).
5. **Fingers** follow the hands: one curl per hand (relaxed 0.35 at rest, 0.25 while speaking, tightening with
   strokes, blended to each keyword gesture's targets; the index finger and thumb separately for pointing).
6. **Noise**: low-passed (1.5 Hz) Gaussian noise, 0.1 deg on body joints, 0.3 on fingers, 0.025 on legs, scaled by
   the emotion's jitter. Root translation starts at (0, 0, 0).

Generator version 1 had four times this noise (it made most of the normalised finger and leg variance independent
of speech); version 2 ran the arm oscillation and the sway at speaker-fixed frequencies with random phases, free of
the speech, and moved the arms as much in pauses as in words.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from hipkit.data.skeleton import JOINT_INDEX, JOINTS, NUM_CHANNELS, NUM_JOINTS, ROTATION_COLUMN

from .gestures import BEAT_STROKES, ICONIC_TRACE_HZ, KEYWORD_POSES, finger_angles, hold_envelope, mirror, stroke_bump
from .styles import EmotionStyle, SpeakerStyle
from .timeline import Timeline

FPS = 120
SIDES = ("Right", "Left")
REST_POSTURE = {"Arm": (0, 8, 78), "ForeArm": (0, 15, 0), "Hand": (0, 0, 5)}
SPEAKING_POSTURE = {"Arm": (0, 20, 72), "ForeArm": (-15, 55, 0), "Hand": (0, 0, 0)}
HARMONICS = (1.0, 0.45, 0.2)
# (joint, axis, degrees) of the phrase-locked torso sway (also the free-running idle sway, at IDLE_SHARE of it) and
# of the speech-locked rhythmic arm motion (arm parts are per side).
SWAY = [("Hips", 1, 1.0), ("Spine", 2, 1.2), ("Spine1", 1, 1.0), ("Spine2", 0, 0.8), ("Spine3", 2, 0.6),
        ("Neck", 1, 1.5), ("Neck1", 0, 1.0), ("RightUpLeg", 2, 0.6), ("LeftUpLeg", 2, 0.6)]
RHYTHM = [("Arm", 1, 4.0), ("Arm", 2, 3.0), ("ForeArm", 1, 10.0), ("Hand", 2, 6.0)]
IDLE_SHARE = 0.3
# One-to-many choices (drawn from the motion stream, so the speech does not determine them): which hands a gesture
# uses, with probabilities for (dominant, other, both); log-normal spread of stroke and gesture sizes; the longest
# extra hold after a keyword gesture (s).
BEAT_HANDS = (0.6, 0.15, 0.25)
DEICTIC_HANDS = (0.75, 0.25, 0.0)
SHAPE_HANDS = (0.4, 0.0, 0.6)
SIZE_SPREAD = 0.3
MAX_EXTRA_HOLD = 0.5
_NOISE_DEGREES = np.array([0.025 if any(p in n for p in ("Leg", "Foot", "Toe")) else
                           0.3 if "Hand" in n and not n.endswith("Hand") else 0.1 for n in JOINTS])


def _quasi_periodic_phase(rng: np.random.Generator, times: np.ndarray, frequency: float) -> np.ndarray:
    """(T,) phase in radians of an oscillator at ``frequency`` Hz whose frequency drifts by about +-5 %."""
    wobble = signal.sosfiltfilt(signal.butter(2, 0.2, fs=FPS, output="sos"), rng.standard_normal(len(times)))
    wobble /= max(np.abs(wobble).max(), 1e-9)
    return 2 * np.pi * (np.cumsum(frequency * (1.0 + 0.05 * wobble)) / FPS + rng.random())


def _harmonics(phase: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(T,) sum of the 3 harmonics of ``phase`` (radians) with per-harmonic phase ``offsets`` (3,)."""
    return sum(h * np.sin(k * phase + o) for k, (h, o) in enumerate(zip(HARMONICS, offsets), start=1))


def _add(angles: np.ndarray, joint: str, values) -> None:
    """Add (T, 3) or (3,) degrees to one joint of ``angles`` (T, 75, 3)."""
    angles[:, JOINT_INDEX[joint]] += values


def _add_posture(angles: np.ndarray, activity: np.ndarray, dominance: dict, emotion: EmotionStyle) -> None:
    """Rest posture blended to the speaking posture by ``activity`` (T,), plus the emotion's posture."""
    for side in SIDES:
        for part, rest in REST_POSTURE.items():
            rest = np.array(rest, float)
            shift = dominance[side] * activity[:, None] * (np.array(SPEAKING_POSTURE[part]) - rest)
            _add(angles, side + part, mirror(rest + shift, side))
    for joint, offset in emotion.posture.items():
        _add(angles, joint, np.array(offset, float))


def _add_periodic(angles: np.ndarray, rng: np.random.Generator, t: np.ndarray, timeline: Timeline,
                  dominance: dict, speaker_id: int, speaker: SpeakerStyle, emotion: EmotionStyle) -> np.ndarray:
    """Speech-locked arm rhythm, phrase-locked and idle torso sway into ``angles``; returns the root translation
    (T, 3) in cm."""
    style_rng = np.random.default_rng(speaker_id)  # the speaker's periodic signature, identical in all its files
    phrase = 2 * np.pi * timeline.phrase_phase(t)
    idle = _quasi_periodic_phase(rng, t, speaker.sway_frequency)
    for joint, axis, degrees in SWAY:
        offsets = style_rng.uniform(0, 2 * np.pi, 3)
        angles[:, JOINT_INDEX[joint], axis] += degrees * (np.sin(phrase + offsets[0]) - np.sin(offsets[0])
                                                          + IDLE_SHARE * _harmonics(idle, offsets))
    side_to_side = 1.5 * np.sin(phrase) + IDLE_SHARE * 1.5 * _harmonics(idle, style_rng.uniform(0, 2 * np.pi, 3))
    front_back = 0.8 * (1 - np.cos(phrase)) / 2 + IDLE_SHARE * 0.8 * _harmonics(idle, style_rng.uniform(0, 2 * np.pi, 3))
    translation = np.stack([side_to_side, 0.3 * np.sin(2 * phrase), front_back], axis=1)
    beat = 2 * np.pi * timeline.beat_phase(t)
    gain = speaker.gesture_size * emotion.motion_energy * np.clip(timeline.loudness(t) / 0.6, 0.0, 1.3)
    for side in SIDES:
        for part, axis, degrees in RHYTHM:
            offsets = np.concatenate([[0.0], style_rng.uniform(0, 2 * np.pi, 2)])
            wave = degrees * dominance[side] * gain * _harmonics(beat, offsets)
            angles[:, JOINT_INDEX[side + part], axis] += wave * mirror(np.ones(3), side)[axis]
    return translation


def _hands(rng: np.random.Generator, probabilities: tuple[float, float, float], dominant: str) -> tuple[str, ...]:
    """Which hands a gesture uses: the dominant one, the other one, or both."""
    other = SIDES[1 - SIDES.index(dominant)]
    return [(dominant,), (other,), SIDES][rng.choice(3, p=probabilities)]


def _add_gestures(angles: np.ndarray, rng: np.random.Generator, t: np.ndarray, activity: np.ndarray,
                  dominance: dict, timeline: Timeline, speaker: SpeakerStyle, emotion: EmotionStyle) -> None:
    """Beat strokes, keyword gestures, emphasis nods and the fingers that follow them into ``angles``; the hands,
    shape, size and hold of each gesture are drawn from ``rng``."""
    energy = speaker.gesture_size * emotion.motion_energy
    curl = {side: 0.35 - 0.1 * activity for side in SIDES}
    index_curl, thumb_curl = dict(curl), {side: np.full(len(t), 0.3) for side in SIDES}
    head = np.zeros((len(t), 3))
    for event in timeline.gestures:
        size = rng.lognormal(0.0, SIZE_SPREAD)
        if event.kind == "beat":
            hands = _hands(rng, BEAT_HANDS, speaker.dominant_hand)
            stroke = BEAT_STROKES[rng.integers(len(BEAT_STROKES))]
            bump = event.strength * energy * size * stroke_bump(t, event.peak)
            for side in hands:
                scale = dominance[side] * bump[:, None]
                for part, offset in stroke.items():
                    _add(angles, side + part, mirror(scale * np.array(offset, float), side))
                curl[side] = curl[side] + 0.15 * scale[:, 0]
            continue
        hands = _hands(rng, DEICTIC_HANDS if event.kind == "deictic" else SHAPE_HANDS, speaker.dominant_hand)
        variants = KEYWORD_POSES[event.kind]
        offsets, (finger, index, thumb), head_offset = variants[rng.integers(len(variants))]
        end = min(timeline.duration, event.end + rng.uniform(0.0, MAX_EXTRA_HOLD))
        envelope = hold_envelope(t, event.start, end)
        level = (0.7 + 0.15 * event.level) * np.sqrt(energy) * size
        head += envelope[:, None] * mirror(np.array(head_offset, float), hands[0])
        for side in hands:
            for part, offset in offsets.items():
                _add(angles, side + part, mirror(level * envelope[:, None] * np.array(offset, float), side))
            if event.kind == "iconic":
                trace = 2 * np.pi * ICONIC_TRACE_HZ * (t - event.start)
                circle = np.stack([0 * t, 8 * np.cos(trace), 10 * np.sin(trace)], 1)
                _add(angles, side + "Arm", mirror(level * envelope[:, None] * circle, side))
            for target, store in ((finger, curl), (index, index_curl), (thumb, thumb_curl)):
                store[side] = store[side] * (1 - envelope) + target * envelope
    _add(angles, "Neck", head)
    emphasis = timeline.emphasis_curve(t) * speaker.expressiveness
    for joint, degrees in (("Neck", 5.0), ("Head", 3.0), ("Spine2", 1.5)):
        angles[:, JOINT_INDEX[joint], 0] += degrees * emphasis
    for side in SIDES:
        for part, values in finger_angles(np.clip(curl[side], 0, 1), np.clip(index_curl[side], 0, 1),
                                          thumb_curl[side]).items():
            _add(angles, side + part, mirror(values, side))


def synthesize_motion(rng: np.random.Generator, timeline: Timeline, speaker_id: int, speaker: SpeakerStyle,
                      emotion: EmotionStyle) -> np.ndarray:
    """(F, 228) channel values, F = round(duration * 120)."""
    frames = int(round(timeline.duration * FPS))
    t = np.arange(frames) / FPS
    angles = np.zeros((frames, NUM_JOINTS, 3))  # (x, y, z) degrees per joint
    activity = timeline.speaking(t)
    dominance = {side: 1.0 if side == speaker.dominant_hand else 0.6 for side in SIDES}
    _add_posture(angles, activity, dominance, emotion)
    translation = _add_periodic(angles, rng, t, timeline, dominance, speaker_id, speaker, emotion)
    _add_gestures(angles, rng, t, activity, dominance, timeline, speaker, emotion)
    noise = signal.sosfiltfilt(signal.butter(2, 1.5, fs=FPS, output="sos"), rng.standard_normal(angles.shape), axis=0)
    angles += noise / noise.std() * _NOISE_DEGREES[None, :, None] * emotion.jitter
    motion = np.zeros((frames, NUM_CHANNELS))
    motion[:, :3] = translation - translation[0]
    columns = ROTATION_COLUMN[:, None] + np.arange(3)  # (J, 3) columns holding Z, X, Y
    motion[:, columns] = angles[:, :, [2, 0, 1]]
    return motion
