"""BeatAlign (BEAT v1, ``utils/metric.py`` ``alignment``): how close motion beats (speed minima) are to audio onsets."""
from __future__ import annotations

import numpy as np
import torch

from hipkit.metrics.modes import check_mode
from hipkit.metrics.onsets import beat_align_onsets, gahr, speed_minima
from hipkit.metrics.ratio import SumRatio

OFFICIAL_GROUPS = ((36, 39),)  # 141[36:39] = RHandR2 (labelled "right wrist" for the raw 228 layout), quirk Q5
WRIST_GROUPS = ((18, 21), (84, 87))  # RightHand, LeftHand in the 141 vector


def beat_align_score(
    pose: np.ndarray,
    wave: np.ndarray,
    fps: float = 15.0,
    sr: int = 16000,
    sigma: float = 0.3,
    order: int = 2,
    t_start: int = 10,
    t_end: int = 500,
    mode: str = "official",
    groups: tuple[tuple[int, int], ...] | None = None,
) -> float | None:
    """One file's BeatAlign. pose (T, 141) de-normalised Euler degrees at ``fps``; wave (S,) at ``sr``, aligned.

    Audio: ``wave[t_start·sr : t_end·sr]`` -> ``beat_align_onsets`` (``mode``). Motion: per column group, speed =
    ‖x[t+1] − x[t]‖ (forward difference of Euler angles), sliced ``[t_start·fps : t_end·fps]``, beats = strict
    local minima (``order``), time = index / fps. Score = GAHR (σ) per group, averaged over groups.
    ``groups`` defaults to the official single group 141[36:39] (``official``) or both wrists (``corrected``).
    Returns None when the audio slice has no onsets (the file then does not count).
    Euler-angle speed is kept in both modes: a ±180° wrap would show as a spike (quirk Q7, not corrected).
    """
    check_mode(mode)
    if pose.ndim != 2:
        raise ValueError(f"BeatAlign expects a (T, D) pose sequence, got shape {pose.shape}")
    groups = groups or (OFFICIAL_GROUPS if mode == "official" else WRIST_GROUPS)
    if max(end for _, end in groups) > pose.shape[1]:
        raise ValueError(f"BeatAlign column groups {groups} exceed the pose width {pose.shape[1]}")
    audio = wave[int(t_start * sr) : int(t_end * sr)]
    if len(audio) < sr or pose.shape[0] <= t_start * fps + 2 * order:
        raise ValueError(
            f"BeatAlign scores from {t_start} s on: got {pose.shape[0]} frames at {fps} fps and "
            f"{len(wave) / sr:.1f} s of audio; pass a smaller t_start for short clips"
        )
    audio_times = beat_align_onsets(audio, sr, mode)
    scores = []
    for begin, end in groups:
        speed = np.linalg.norm(np.diff(pose[:, begin:end].astype(np.float64), axis=0), axis=1)
        motion_times = speed_minima(speed[int(t_start * fps) : int(t_end * fps)], order) / fps
        scores.append(gahr(motion_times, audio_times, sigma))
    return None if scores[0] is None else float(np.mean(scores))


class BeatAlign(SumRatio):
    """BeatAlign averaged over files: unweighted as the official code, or ``frame_weighted`` by the number of
    scored motion frames (quirk Q8).

    ``update(pose, audio)``: pose (B, T, 141) de-normalised degrees at ``fps``; audio (B, S) waveform at ``sr``,
    aligned to the poses; each batch row is one whole file (test batches are B = 1). Onsets are computed on the
    waveform given: the official test fed the *normalised* waveform (quirk Q6); a pure gain leaves the onsets
    unchanged, the mean shift can move a few backtracked onsets by some frames (RMS includes DC). Files without audio onsets are skipped (the official code would divide by zero).
    """

    higher_is_better = True
    nothing_scored = "no file with audio onsets was scored"

    def __init__(
        self,
        sigma: float = 0.3,
        order: int = 2,
        fps: float = 15.0,
        sr: int = 16000,
        t_start: int = 10,
        t_end: int = 500,
        mode: str = "official",
        groups: list[tuple[int, int]] | None = None,
        frame_weighted: bool = False,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        check_mode(mode)
        self.frame_weighted = frame_weighted
        self.settings = dict(
            fps=fps, sr=sr, sigma=sigma, order=order, t_start=t_start, t_end=t_end, mode=mode,
            groups=tuple(tuple(g) for g in groups) if groups else None,
        )

    def update(self, pose: torch.Tensor, audio: torch.Tensor) -> None:
        if pose.ndim != 3 or audio.ndim != 2 or pose.shape[0] != audio.shape[0]:
            raise ValueError(
                f"BeatAlign.update expects pose (B, T, D) and audio (B, S), got {tuple(pose.shape)} and {tuple(audio.shape)}"
            )
        for seq, wave in zip(pose.detach().cpu().numpy(), audio.detach().cpu().numpy()):
            score = beat_align_score(seq, wave, **self.settings)
            if score is not None:
                fps, t_start, t_end = self.settings["fps"], self.settings["t_start"], self.settings["t_end"]
                weight = min(len(seq) - 1, int(t_end * fps)) - int(t_start * fps) if self.frame_weighted else 1
                self.numerator += score * weight
                self.denominator += weight
