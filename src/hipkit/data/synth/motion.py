"""Body and hand motion of one file: ``synthesize_motion(...) -> (F, 228)`` BVH channel rows at 120 fps.

Angles (degrees) are built per joint as (x, y, z) and written in the channel order of ``rest_pose``
(Hips: X/Y/Z position then Z, X, Y rotation; others Z, X, Y). The motion is a sum of:

1. **Posture**: a rest posture (arms hanging, elbows slightly bent, fingers relaxed) blended with a speaking
   posture (hands in front of the torso, the dominant hand higher) by the speech activity of the timeline
   (``Timeline.speaking``: hands reach gesture space 0.15 s before a phrase and leave it 0.15 s after, 0.5 s ramps),
   so the speaker is at rest in pauses longer than 1.3 s; plus the emotion's posture offsets (``EmotionStyle``).
2. **Periodic part**: torso / neck / hip sway and root translation at the speaker's ``sway_frequency`` and an arm
   oscillation at its ``arm_frequency`` (both times the emotion's rate), each with 3 harmonics (1, 0.45, 0.2) whose
   phases are fixed per speaker (seeded by the speaker id, so they are shared by all files of a speaker); the arm
   oscillation grows from 25 % at rest to 100 % while speaking. The phase drifts slowly (+-5 % frequency).
3. **Non-periodic part**: beat strokes (``gestures.stroke_bump``: forearm lifts, then drops fast with the wrist
   flicking, speed peak at the accented syllable onset), keyword gestures over the semantic intervals
   (``gestures.KEYWORD_POSES``), and nods / torso leans on emphasis events (``Timeline.emphasis_curve``, the same
   curve that raises the brows in the face).
4. **Fingers** follow the hands: one curl per hand (relaxed 0.35 at rest, 0.25 while speaking, tightening with
   strokes, blended to each keyword gesture's targets; the index finger and thumb separately for pointing).
5. **Noise**: low-passed (1.5 Hz) Gaussian noise, 0.1 deg on body joints, 0.3 on fingers, 0.025 on legs, scaled by
   the emotion's jitter. Root translation starts at (0, 0, 0). (Generator version 1 had four times this noise: on
   the per-channel normalised pose it made most of the finger and leg variance independent of speech, so that even
   the conditional mean E[motion | speech] scored a worse FGD than real motion paired with the wrong audio.)
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from hipkit.data.skeleton import JOINT_INDEX, JOINTS, NUM_CHANNELS, NUM_JOINTS, ROTATION_COLUMN

from .gestures import ICONIC_TRACE_HZ, KEYWORD_POSES, finger_angles, hold_envelope, mirror, stroke_bump
from .styles import EmotionStyle, SpeakerStyle
from .timeline import Timeline

FPS = 120
SIDES = ("Right", "Left")
REST_POSTURE = {"Arm": (0, 8, 78), "ForeArm": (0, 15, 0), "Hand": (0, 0, 5)}
SPEAKING_POSTURE = {"Arm": (0, 20, 72), "ForeArm": (-15, 55, 0), "Hand": (0, 0, 0)}
HARMONICS = (1.0, 0.45, 0.2)
# (joint, axis, degrees) of the periodic sway and of the arm oscillation (arm parts are per side).
SWAY = [("Hips", 1, 1.0), ("Spine", 2, 1.2), ("Spine1", 1, 1.0), ("Spine2", 0, 0.8), ("Spine3", 2, 0.6),
        ("Neck", 1, 1.5), ("Neck1", 0, 1.0), ("RightUpLeg", 2, 0.6), ("LeftUpLeg", 2, 0.6)]
ARM_OSCILLATION = [("Arm", 1, 3.0), ("Arm", 2, 2.0), ("ForeArm", 1, 6.0), ("Hand", 2, 4.0)]
_NOISE_DEGREES = np.array([0.025 if any(p in n for p in ("Leg", "Foot", "Toe")) else
                           0.3 if "Hand" in n and not n.endswith("Hand") else 0.1 for n in JOINTS])


def _quasi_periodic_phase(rng: np.random.Generator, times: np.ndarray, frequency: float) -> np.ndarray:
    """(T,) phase in radians of an oscillator at ``frequency`` Hz whose frequency drifts by about +-5 %."""
    wobble = signal.sosfiltfilt(signal.butter(2, 0.2, fs=FPS, output="sos"), rng.standard_normal(len(times)))
    wobble /= max(np.abs(wobble).max(), 1e-9)
    return 2 * np.pi * (np.cumsum(frequency * (1.0 + 0.05 * wobble)) / FPS + rng.random())


def _harmonics(phase: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(T,) sum of the 3 harmonics of ``phase`` with per-harmonic phase ``offsets`` (3,)."""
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


def _add_periodic(angles: np.ndarray, rng: np.random.Generator, t: np.ndarray, activity: np.ndarray,
                  dominance: dict, speaker_id: int, speaker: SpeakerStyle, emotion: EmotionStyle) -> np.ndarray:
    """Torso sway and arm oscillation into ``angles``; returns the root translation (T, 3) in cm."""
    style_rng = np.random.default_rng(speaker_id)  # the speaker's periodic signature, identical in all its files
    sway_phase = _quasi_periodic_phase(rng, t, speaker.sway_frequency * emotion.rate)
    for joint, axis, degrees in SWAY:
        angles[:, JOINT_INDEX[joint], axis] += degrees * _harmonics(sway_phase, style_rng.uniform(0, 2 * np.pi, 3))
    side_to_side, front_back = (_harmonics(sway_phase, style_rng.uniform(0, 2 * np.pi, 3)) for _ in range(2))
    translation = np.stack([1.5 * side_to_side, 0.3 * np.sin(2 * sway_phase), 0.8 * front_back], axis=1)
    arm_phase = _quasi_periodic_phase(rng, t, speaker.arm_frequency * emotion.rate)
    arm_gain = speaker.gesture_size * emotion.motion_energy * (0.25 + 0.75 * activity)
    for side in SIDES:
        for part, axis, degrees in ARM_OSCILLATION:
            wave = degrees * dominance[side] * arm_gain * _harmonics(arm_phase, style_rng.uniform(0, 2 * np.pi, 3))
            angles[:, JOINT_INDEX[side + part], axis] += wave * mirror(np.ones(3), side)[axis]
    return translation


def _add_gestures(angles: np.ndarray, t: np.ndarray, activity: np.ndarray, dominance: dict, timeline: Timeline,
                  speaker: SpeakerStyle, emotion: EmotionStyle) -> None:
    """Beat strokes, keyword gestures, emphasis nods and the fingers that follow them into ``angles``."""
    energy = speaker.gesture_size * emotion.motion_energy
    curl = {side: 0.35 - 0.1 * activity for side in SIDES}
    index_curl, thumb_curl = dict(curl), {side: np.full(len(t), 0.3) for side in SIDES}
    head = np.zeros((len(t), 3))
    for event in timeline.gestures:
        if event.kind == "beat":
            bump = event.strength * energy * stroke_bump(t, event.peak)
            for side in event.hands:
                scale = dominance[side] * bump[:, None]
                _add(angles, side + "ForeArm", mirror(scale * (0, 24, 0), side))
                _add(angles, side + "Arm", mirror(scale * (0, 10, 0), side))
                _add(angles, side + "Hand", mirror(scale * (0, 0, -15), side))
                curl[side] = curl[side] + 0.15 * scale[:, 0]
            continue
        envelope = hold_envelope(t, event.start, event.end)
        level = (0.7 + 0.15 * event.level) * np.sqrt(energy)
        offsets, (finger, index, thumb), head_offset = KEYWORD_POSES[event.kind]
        head += envelope[:, None] * mirror(np.array(head_offset, float), speaker.dominant_hand)
        for side in event.hands:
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
    translation = _add_periodic(angles, rng, t, activity, dominance, speaker_id, speaker, emotion)
    _add_gestures(angles, t, activity, dominance, timeline, speaker, emotion)
    noise = signal.sosfiltfilt(signal.butter(2, 1.5, fs=FPS, output="sos"), rng.standard_normal(angles.shape), axis=0)
    angles += noise / noise.std() * _NOISE_DEGREES[None, :, None] * emotion.jitter
    motion = np.zeros((frames, NUM_CHANNELS))
    motion[:, :3] = translation - translation[0]
    columns = ROTATION_COLUMN[:, None] + np.arange(3)  # (J, 3) columns holding Z, X, Y
    motion[:, columns] = angles[:, :, [2, 0, 1]]
    return motion
