"""Gesture building blocks: time kernels, arm poses of the keyword gestures, finger curl -> finger angles.

Arm and finger angles are written for the **right** side as (x, y, z) degrees in BVH joint axes (``rest_pose``
frame: Y up, facing +Z, right arm along -X): Arm z+ lowers the arm toward the body, Arm/ForeArm y+ swings forward
(elbow flexion), ForeArm x twists the forearm (x- turns the palm up), Hand z+ flexes the wrist, finger z+ curls,
Shoulder z- shrugs. ``mirror`` maps a right-side triplet to the left side (y and z change sign).

- ``hold_envelope``: 0 -> 1 -> 0 over [start, end] with raised-cosine ramps (C1, so angles stay smooth).
- ``stroke_bump``: asymmetric Gaussian, a slow rise (preparation) and a fast fall (stroke) whose largest speed
  is exactly at ``peak``.
- ``KEYWORD_POSES``: per gesture kind, two variants of the offsets added (times level scale and envelope) to the
  speaking posture, and the finger curl targets: deictic = point (forward, or out to the side; index open, other
  fingers curled, head turned toward the hand), iconic = shape (hands in front with palms facing, cupped fingers and
  a circular trace, or raised with the wrists bent), metaphoric = open palms (arms out, palms up, fingers open, head
  up; or offered forward).
- ``BEAT_STROKES``: the two shapes of a beat stroke (a downward flick of the forearm, or a sideways chop).
"""
from __future__ import annotations

import numpy as np

MIRROR = np.array([1.0, -1.0, -1.0])
FINGERS = ("Middle", "Ring", "Pinky", "Index")
_CURL_PER_SEGMENT = (60.0, 75.0, 50.0, 10.0)  # degrees at curl 1 for finger segments 1..4
_CURL_PER_FINGER = {"Middle": 1.0, "Ring": 1.05, "Pinky": 1.1, "Index": 0.95}


def mirror(angles: np.ndarray, side: str) -> np.ndarray:
    """Right-side (..., 3) angles -> the same movement on ``side``."""
    return angles if side == "Right" else angles * MIRROR


def hold_envelope(times: np.ndarray, start: float, end: float, ramp: float = 0.3) -> np.ndarray:
    """(T,) 0 outside [start, end], 1 inside after a raised-cosine ramp of ``ramp`` s at each end."""
    ramp = max(1e-3, min(ramp, (end - start) / 2))
    rise = np.clip((times - start) / ramp, 0.0, 1.0)
    fall = np.clip((end - times) / ramp, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * np.minimum(rise, fall))


def stroke_bump(times: np.ndarray, peak: float, rise: float = 0.25, fall: float = 0.06) -> np.ndarray:
    """(T,) bump of height 1 at ``peak - fall``; rise width ``rise`` s, fall width ``fall`` s (speed max at peak)."""
    centre = peak - fall
    width = np.where(times < centre, rise, fall)
    return np.exp(-0.5 * ((times - centre) / width) ** 2)


# kind -> the variants a keyword gesture of that kind may take (one is drawn per gesture): (arm offsets per joint
# part at full level, (curl, index curl, thumb curl) targets, head offset (x, y, z)).
KEYWORD_POSES: dict[str, tuple[tuple[dict[str, tuple[float, float, float]], tuple[float, float, float], tuple], ...]] = {
    "deictic": (({"Arm": (0, 45, -20), "ForeArm": (0, -35, 0), "Hand": (0, 0, -5)}, (0.9, 0.0, 0.6), (0, -8, 0)),
                ({"Arm": (0, 10, -45), "ForeArm": (0, -20, 0), "Hand": (0, 0, -5)}, (0.9, 0.0, 0.6), (0, -15, 0))),
    "iconic": (({"Arm": (0, 25, -10), "ForeArm": (-50, 15, 0), "Hand": (0, 0, 5)}, (0.45, 0.45, 0.4), (2, 0, 0)),
               ({"Arm": (0, 35, -5), "ForeArm": (-20, 35, 0), "Hand": (0, 0, 25)}, (0.6, 0.6, 0.5), (4, 0, 0))),
    "metaphoric": (({"Arm": (0, 20, -25), "ForeArm": (-80, 10, 0), "Hand": (0, 0, -10)}, (0.02, 0.02, 0.05),
                    (-3, 0, 3)),
                   ({"Arm": (0, 40, -15), "ForeArm": (-60, -10, 0), "Hand": (0, 0, -20)}, (0.1, 0.1, 0.1),
                    (-5, 0, 0))),
}
# The two shapes a beat stroke may take, per joint part: a downward flick of the forearm, or a sideways chop.
BEAT_STROKES: tuple[dict[str, tuple[float, float, float]], ...] = (
    {"ForeArm": (0, 24, 0), "Arm": (0, 10, 0), "Hand": (0, 0, -15)},
    {"Arm": (0, 6, -14), "ForeArm": (-20, 8, 0), "Hand": (0, 0, 10)},
)
ICONIC_TRACE_HZ = 1.2  # circular trace of the iconic gesture: Arm z and y on a circle of 10 / 8 degrees


def _about(axis: int, degrees: np.ndarray) -> np.ndarray:
    """(T,) degrees -> (T, 3) rotation about one BVH axis (0 x, 1 y, 2 z)."""
    out = np.zeros(degrees.shape + (3,))
    out[..., axis] = degrees
    return out


def finger_angles(curl: np.ndarray, index_curl: np.ndarray, thumb_curl: np.ndarray) -> dict[str, np.ndarray]:
    """Right-hand finger joint part name (e.g. "HandIndex2") -> (T, 3) angles for curls in [0, 1] of shape (T,)."""
    out = {}
    for finger in FINGERS:
        amount = (index_curl if finger == "Index" else curl) * _CURL_PER_FINGER[finger]
        for segment, degrees in enumerate(_CURL_PER_SEGMENT, start=1):
            out[f"Hand{finger}{segment}"] = _about(2, degrees * amount)
        if finger != "Middle":  # metacarpal joints spread the open hand a little
            out[f"Hand{finger}"] = _about(1, {"Ring": -2.0, "Pinky": -5.0, "Index": 3.0}[finger] * (1.0 - amount))
    out["HandThumb1"] = _about(0, 20 * thumb_curl) + _about(1, -10 * thumb_curl)
    for segment, degrees in ((2, 25), (3, 30), (4, 10)):
        out[f"HandThumb{segment}"] = _about(2, degrees * thumb_curl)
    return out
