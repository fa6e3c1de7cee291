"""Several audio encoders' features side by side: ``(S,)`` 16 kHz -> ``(n_frames, D_1 + ... + D_k)``.

For a system that reads two kinds of audio from the DataModule's one ``audio_features`` tensor, e.g. DiffSHEG's
mel spectrogram and HuBERT features (``encoders: [LibrosaFeatures, Wav2Vec2Features(model_type: hubert)]``, the
HuBERT columns last, where ``DiffSHEG(hubert_dim=...)`` reads them). The columns are in the order of ``encoders``; the
DataModule standardises every column with the train split's statistics, as for any encoder.
"""
from __future__ import annotations

import numpy as np

from hipkit.audio.base import AudioEncoder


class ConcatFeatures(AudioEncoder):
    """[encoders[0] (D_1), ..., encoders[-1] (D_k)] per frame; ``(S,)`` 16 kHz -> ``(n_frames, sum D_i)``.

    Args:
        encoders: the audio encoders, all at the same ``fps`` (this encoder's).
    """

    def __init__(self, encoders: list[AudioEncoder]) -> None:
        if not encoders:
            raise ValueError("ConcatFeatures needs at least one encoder in encoders")
        rates = {encoder.fps for encoder in encoders}
        if len(rates) != 1:
            raise ValueError(f"ConcatFeatures: every encoder must have the same fps, got {sorted(rates)}")
        super().__init__(fps=rates.pop())
        self.encoders = list(encoders)

    @property
    def dim(self) -> int:
        return sum(encoder.dim for encoder in self.encoders)

    def settings(self) -> dict:
        return super().settings() | {"encoders": [encoder.settings() for encoder in self.encoders]}

    def encode(self, wave: np.ndarray, n_frames: int) -> np.ndarray:
        """wave (S,) float32 16 kHz -> (n_frames, sum D_i) float32, in the order of ``encoders``."""
        return np.concatenate([encoder.encode(wave, n_frames) for encoder in self.encoders], axis=1)
