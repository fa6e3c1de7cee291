"""HIP's audio features h^v (paper §III-C/D): frozen wav2vec 2.0 content (ASR) features concatenated with frozen
wav2vec 2.0 speech-emotion features, both at the pose frame rate.

Each model is a LOCAL folder written by ``save_pretrained`` (``hipkit.audio.wav2vec2``: never a hub name), e.g. a copy
of ``facebook/wav2vec2-base-960h`` (content) and of a wav2vec2 emotion classifier such as
``superb/wav2vec2-base-superb-er`` (emotion; its classification head is not loaded, the encoder's hidden states are
the features). Both are aligned to pose frames as ``Wav2Vec2Features`` does.

Fidelity notes: the paper names the two models' kind (ASR and emotion classification from wav2vec 2.0) but not the
checkpoints, the layer or any normalisation; hipkit takes each model's last hidden state unless ``*_layer`` is set,
and feeds the concatenation to every consumer of the DataModule's audio features (face generator and fusion net,
as the paper's h^v). ``recipes/hip_beat.yaml`` uses it; the embedded-corpus recipes keep ``LibrosaFeatures``,
since the pretrained weights cannot be bundled or downloaded and every command must run on a fresh machine.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hipkit.audio.base import AudioEncoder
from hipkit.audio.wav2vec2 import Wav2Vec2Features


class ContentEmotionFeatures(AudioEncoder):
    """[content (D_c), emotion (D_e)] wav2vec 2.0 features; ``(S,)`` 16 kHz -> ``(n_frames, D_c + D_e)``.

    Args:
        content_dir: local folder of the ASR (content) wav2vec 2.0 model.
        emotion_dir: local folder of the speech-emotion wav2vec 2.0 model.
        fps: pose frame rate.
        content_layer, emotion_layer: hidden-state index of each model; None = its last hidden state.
        device: torch device for both forward passes.
    """

    def __init__(self, content_dir: Path, emotion_dir: Path, fps: float = 15.0, content_layer: int | None = None,
                 emotion_layer: int | None = None, device: str = "cpu") -> None:
        super().__init__(fps=fps)
        self.content = Wav2Vec2Features(content_dir, fps=fps, layer=content_layer, device=device)
        self.emotion = Wav2Vec2Features(emotion_dir, fps=fps, layer=emotion_layer, device=device)

    @property
    def dim(self) -> int:
        return self.content.dim + self.emotion.dim

    def settings(self) -> dict:
        return super().settings() | {"content": self.content.settings(), "emotion": self.emotion.settings()}

    def encode(self, wave: np.ndarray, n_frames: int) -> np.ndarray:
        """wave (S,) float32 16 kHz -> (n_frames, D_c + D_e) float32, content columns first."""
        return np.concatenate([self.content.encode(wave, n_frames), self.emotion.encode(wave, n_frames)], axis=1)
