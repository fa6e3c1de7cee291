"""ARKit facial blendshapes of one file: ``synthesize_face(...) -> (F, 52)`` weights in [0, 1] at 60 fps.

- **Lip sync**: every syllable opens the mouth over its vowel (raised-cosine window from 30 ms before the vowel
  onset to 30 ms after the syllable end) by its vowel's jaw opening times its loudness: ``jawOpen``,
  ``mouthLowerDown*``, ``mouthUpperUp*`` follow that opening; rounded vowels add ``mouthFunnel`` / ``mouthPucker``,
  spread vowels ``mouthStretch*``; plosive onsets close and press the lips.
- **Blinks**: Poisson at 0.28 / s times the emotion's rate, plus one at 40 % of phrase ends; 150 ms each.
- **Gaze**: slow (0.5 Hz low-passed) horizontal and vertical wander on the ``eyeLook*`` shapes.
- **Brows on emphasis**: ``browInnerUp`` and ``browOuterUp*`` rise with ``Timeline.emphasis_curve``, the curve
  that also drives the head nods and torso leans of the body (the face-body coupling HIP's cascade relies on).
- **Emotion**: the emotion's blendshape baseline (``styles.EmotionStyle.face``, e.g. smile for happiness, brow
  down for anger), times the speaker's expressiveness, slowly modulated by +-20 %.
- Small smoothed noise on every shape; ``tongueOut`` stays 0.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from .gestures import hold_envelope
from .lexicon import OPENING, PLOSIVE, ROUNDING, SPREADING
from .styles import EmotionStyle, SpeakerStyle
from .timeline import Timeline

FPS = 60
# The 52 ARKit blendshapes in Apple's documented (ARFaceAnchor.BlendShapeLocation) grouping order.
ARKIT_NAMES = [
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft", "eyeSquintLeft",
    "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
    "eyeSquintRight", "eyeWideRight", "jawForward", "jawLeft", "jawRight", "jawOpen", "mouthClose", "mouthFunnel",
    "mouthPucker", "mouthLeft", "mouthRight", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft",
    "mouthFrownRight", "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthPressLeft", "mouthPressRight",
    "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft", "mouthUpperUpRight", "browDownLeft",
    "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "cheekPuff", "cheekSquintLeft",
    "cheekSquintRight", "noseSneerLeft", "noseSneerRight", "tongueOut",
]
_INDEX = {name: i for i, name in enumerate(ARKIT_NAMES)}


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, ...], cutoff: float) -> np.ndarray:
    """Gaussian noise low-passed at ``cutoff`` Hz along axis 0, unit standard deviation."""
    noise = signal.sosfiltfilt(signal.butter(2, cutoff, fs=FPS, output="sos"), rng.standard_normal(shape), axis=0)
    return noise / max(noise.std(), 1e-9)


def mouth_articulation(timeline: Timeline, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T,) mouth opening, lip rounding and lip spreading at ``times`` from the syllables."""
    opening, rounding, spreading = (np.zeros(len(times)) for _ in range(3))
    for nucleus, end, vowel, gain in zip(timeline.syl_nucleus, timeline.syl_end, timeline.syl_vowel,
                                         timeline.syl_gain):
        lo, hi = np.searchsorted(times, [nucleus - 0.03, end + 0.03])
        window = hold_envelope(times[lo:hi], nucleus - 0.03, end + 0.03, ramp=0.06) * gain
        opening[lo:hi] = np.maximum(opening[lo:hi], OPENING[vowel] * window)
        rounding[lo:hi] = np.maximum(rounding[lo:hi], ROUNDING[vowel] * window)
        spreading[lo:hi] = np.maximum(spreading[lo:hi], SPREADING[vowel] * window)
    return opening, rounding, spreading


def synthesize_face(rng: np.random.Generator, timeline: Timeline, speaker: SpeakerStyle,
                    emotion: EmotionStyle) -> np.ndarray:
    """(F, 52) blendshape weights, F = round(duration * 60)."""
    frames = int(round(timeline.duration * FPS))
    t = np.arange(frames) / FPS
    weights = np.zeros((frames, len(ARKIT_NAMES)))

    def add(names: str, values) -> None:
        for name in names.split():
            weights[:, _INDEX[name]] += values

    opening, rounding, spreading = mouth_articulation(timeline, t)
    add("jawOpen", 0.04 + 0.55 * opening * (0.7 + 0.3 * emotion.energy))
    add("mouthLowerDownLeft mouthLowerDownRight", 0.4 * opening)
    add("mouthUpperUpLeft mouthUpperUpRight", 0.15 * opening)
    add("mouthFunnel", 0.5 * rounding)
    add("mouthPucker", 0.4 * rounding)
    add("mouthStretchLeft mouthStretchRight", 0.3 * spreading)
    for start, nucleus, onset in zip(timeline.syl_start, timeline.syl_nucleus, timeline.syl_onset):
        if onset == PLOSIVE and nucleus - start > 0.02:
            closure = hold_envelope(t, start, nucleus, ramp=0.4 * (nucleus - start))
            add("mouthClose", 0.3 * closure)
            add("mouthPressLeft mouthPressRight", 0.2 * closure)

    blinks = list(np.cumsum(rng.exponential(1.0 / (0.28 * emotion.rate), size=int(timeline.duration) + 2)))
    blinks += [end + 0.05 for _, end in timeline.phrases if rng.random() < 0.4]
    for blink in blinks:
        if blink < timeline.duration - 0.2:
            add("eyeBlinkLeft eyeBlinkRight", hold_envelope(t, blink, blink + 0.15, ramp=0.06))

    gaze = 0.12 * _smooth_noise(rng, (frames, 2), 0.5)
    right, up = np.clip(gaze, 0, None).T
    left, down = np.clip(-gaze, 0, None).T
    add("eyeLookOutLeft eyeLookInRight", left)
    add("eyeLookInLeft eyeLookOutRight", right)
    add("eyeLookUpLeft eyeLookUpRight", up)
    add("eyeLookDownLeft eyeLookDownRight", down)

    emphasis = timeline.emphasis_curve(t) * speaker.expressiveness
    add("browInnerUp", 0.35 * emphasis)
    add("browOuterUpLeft browOuterUpRight", 0.3 * emphasis)
    mood = speaker.expressiveness * (1.0 + 0.2 * _smooth_noise(rng, (frames,), 0.2))
    for name, baseline in emotion.face.items():
        add(name, baseline * mood)

    weights += 0.015 * _smooth_noise(rng, weights.shape, 2.0)
    weights[:, _INDEX["tongueOut"]] = 0.0
    return np.clip(weights, 0.0, 1.0)
