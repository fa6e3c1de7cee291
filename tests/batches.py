"""Tiny random batches in the DataModule's contract (docs/ARCHITECTURE.md), shared by component and system tests."""
import torch

from hipkit.data.layout import BEAT, PoseLayout


def random_batch(b: int = 2, t: int = 12, audio_dim: int = 6, face_dim: int = 5, vocab: int = 20,
                 seed: int = 0, layout: PoseLayout = BEAT) -> dict:
    """Seeded batch: pose (b, t, D), positions (b, t, J, 3) of ``layout`` (BEAT: 141, 47), face (b, t, face_dim),
    audio_features (b, t, audio_dim), word / emotion (b, t) ids, semantic (b, t) in [0, 1), speaker (b,)."""
    g = torch.Generator().manual_seed(seed)
    return {
        "pose": torch.randn(b, t, layout.dim, generator=g),
        "positions": 10 * torch.randn(b, t, len(layout.joints), 3, generator=g),
        "face": torch.randn(b, t, face_dim, generator=g),
        "audio_features": torch.randn(b, t, audio_dim, generator=g),
        "word": torch.randint(0, vocab, (b, t), generator=g),
        "emotion": torch.randint(0, 8, (b, t), generator=g),
        "semantic": torch.rand(b, t, generator=g),
        "speaker": torch.randint(0, 30, (b,), generator=g),
    }
