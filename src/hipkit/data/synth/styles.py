"""Per-speaker and per-emotion parameters of the embedded corpus.

- ``SPEAKERS``: BEAT's four English benchmark speakers, id -> name (docs/FORMATS.md 1.3).
- ``EMOTIONS`` and ``emotion_of_take``: the emotion class of a take index exactly as BEAT assigns it (1.1);
  conversation takes are neutral.
- ``SpeakerStyle``: voice (pitch, range, tempo, loudness, formant scale), body (size, dominant hand, idle sway
  frequency, gesture size, how often a pitch accent gets a beat stroke) and face expressiveness.
- ``EmotionStyle``: modulation of voice (pitch shift, range, energy, rate), motion (energy, speed, posture offsets in
  degrees) and face (blendshape baseline) for each of the 8 classes.

The numbers are invented but ordered plausibly (female voices higher, sadness low/slow/slumped, anger loud/fast...);
they only need to make speakers and emotions distinguishable and internally consistent.
"""
from __future__ import annotations

from dataclasses import dataclass, field

SPEAKERS: dict[int, str] = {2: "scott", 4: "lawrence", 6: "carla", 8: "catherine"}
EMOTIONS = ["neutral", "happiness", "anger", "sadness", "contempt", "surprise", "fear", "disgust"]
# First speech take of each non-neutral emotion block; the block runs to the next start - 1 (last block to 118).
EMOTION_BLOCK_STARTS = [65, 73, 81, 87, 95, 103, 111]
LAST_SPEECH_TAKE = 118


def emotion_of_take(kind: int, take: int) -> int:
    """Emotion class 0..7 of take ``take`` (1..118) of type ``kind`` (0 speech, 1 conversation -> always 0)."""
    if kind == 1:
        return 0
    if not 1 <= take <= LAST_SPEECH_TAKE:
        raise ValueError(f"speech take index must be in 1..{LAST_SPEECH_TAKE}, got {take}")
    return sum(take >= start for start in EMOTION_BLOCK_STARTS)


@dataclass(frozen=True)
class SpeakerStyle:
    """Style of one speaker. Frequencies in Hz, pitch in Hz / semitones, angles in degrees."""

    f0: float  # mean voice pitch
    pitch_range: float  # semitones of a full pitch accent
    syllable_rate: float  # syllables per second
    loudness: float  # peak-ish waveform amplitude of a stressed vowel
    formant_scale: float  # vocal-tract length factor (female > 1)
    body_scale: float  # skeleton size factor
    dominant_hand: str  # "Right" or "Left"
    sway_frequency: float  # fundamental of the small free-running (idle) torso / root sway
    gesture_size: float  # scale of strokes and keyword gestures
    beat_probability: float  # chance that a pitch accent gets a beat stroke
    expressiveness: float  # scale of facial emotion and brow events
    pause_scale: float  # scale of pauses between phrases


SPEAKER_STYLES: dict[int, SpeakerStyle] = {
    2: SpeakerStyle(115, 4.0, 4.6, 0.55, 1.00, 1.03, "Right", 0.31, 1.00, 0.65, 1.0, 1.0),
    4: SpeakerStyle(98, 3.0, 4.0, 0.60, 0.96, 1.06, "Right", 0.24, 1.25, 0.75, 0.8, 1.2),
    6: SpeakerStyle(205, 5.0, 4.9, 0.50, 1.16, 0.94, "Left", 0.38, 0.85, 0.60, 1.2, 0.85),
    8: SpeakerStyle(190, 4.5, 4.3, 0.52, 1.12, 0.96, "Right", 0.28, 1.10, 0.70, 1.0, 1.0),
}


@dataclass(frozen=True)
class EmotionStyle:
    """Modulation of one emotion class relative to neutral."""

    pitch_shift: float  # semitones added to the speaker's f0
    range_scale: float  # scale of pitch accents
    energy: float  # scale of loudness
    rate: float  # scale of syllable rate (and so of the speech-locked rhythm of the motion)
    motion_energy: float  # scale of gesture amplitudes
    jitter: float  # scale of pitch and motion tremor
    posture: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # joint -> (x, y, z) degrees
    face: dict[str, float] = field(default_factory=dict)  # ARKit name -> baseline weight


EMOTION_STYLES: list[EmotionStyle] = [
    EmotionStyle(0.0, 1.0, 1.0, 1.0, 1.0, 1.0),  # neutral
    EmotionStyle(2.0, 1.3, 1.15, 1.08, 1.2, 1.0, {"Neck": (-3, 0, 0), "Spine2": (-1, 0, 0)},  # happiness
                 {"mouthSmileLeft": 0.55, "mouthSmileRight": 0.55, "cheekSquintLeft": 0.35,
                  "cheekSquintRight": 0.35, "eyeSquintLeft": 0.2, "eyeSquintRight": 0.2}),
    EmotionStyle(1.0, 1.2, 1.4, 1.1, 1.45, 1.2, {"Spine1": (4, 0, 0), "Neck": (2, 0, 0)},  # anger
                 {"browDownLeft": 0.6, "browDownRight": 0.6, "noseSneerLeft": 0.2, "noseSneerRight": 0.2,
                  "mouthPressLeft": 0.2, "mouthPressRight": 0.2, "eyeSquintLeft": 0.25, "eyeSquintRight": 0.25}),
    EmotionStyle(-2.0, 0.6, 0.7, 0.82, 0.6, 0.8, {"Spine1": (6, 0, 0), "Neck": (9, 0, 0),  # sadness
                 "RightShoulder": (0, 0, 4), "LeftShoulder": (0, 0, -4)},
                 {"browInnerUp": 0.5, "mouthFrownLeft": 0.45, "mouthFrownRight": 0.45, "eyeLookDownLeft": 0.2,
                  "eyeLookDownRight": 0.2, "mouthShrugLower": 0.2}),
    EmotionStyle(-1.0, 0.9, 0.9, 0.92, 0.85, 1.0, {"Neck": (-2, 5, 6)},  # contempt
                 {"mouthSmileLeft": 0.4, "mouthDimpleLeft": 0.3, "eyeSquintLeft": 0.15, "browDownRight": 0.2}),
    EmotionStyle(3.0, 1.5, 1.2, 1.05, 1.3, 1.0, {"Neck": (-5, 0, 0), "RightShoulder": (0, 0, -4),  # surprise
                 "LeftShoulder": (0, 0, 4)},
                 {"browInnerUp": 0.6, "browOuterUpLeft": 0.6, "browOuterUpRight": 0.6, "eyeWideLeft": 0.5,
                  "eyeWideRight": 0.5, "jawOpen": 0.1}),
    EmotionStyle(2.5, 0.8, 0.85, 1.15, 0.8, 2.0, {"Spine1": (-3, 0, 0), "RightShoulder": (0, 0, -6),  # fear
                 "LeftShoulder": (0, 0, 6), "RightArm": (0, 0, 6), "LeftArm": (0, 0, -6)},
                 {"browInnerUp": 0.55, "eyeWideLeft": 0.45, "eyeWideRight": 0.45, "mouthStretchLeft": 0.35,
                  "mouthStretchRight": 0.35}),
    EmotionStyle(-1.5, 0.8, 1.0, 0.9, 0.9, 1.0, {"Spine1": (-3, 0, 0), "Neck": (-2, -8, 0)},  # disgust
                 {"noseSneerLeft": 0.5, "noseSneerRight": 0.5, "mouthUpperUpLeft": 0.35, "mouthUpperUpRight": 0.35,
                  "browDownLeft": 0.35, "browDownRight": 0.35}),
]
