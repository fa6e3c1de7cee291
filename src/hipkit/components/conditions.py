"""Encoders of the controllable inputs (HIP §III-C): transcript h^text, emotion h^emo and speaker h^id per frame.

word (B, T) -> ``WordEmbedding`` (B, T, word_dim); emotion (B, T) -> Embedding (B, T, 8); speaker (B,) ->
Embedding (B, 8) repeated over T. Output: their concatenation (B, T, word_dim + 16), in that order.

The paper encodes ID and emotion "into R^{8 x T}" and "the transcript is also encoded", without naming layers; plain
embedding tables are used here (CaMN adds small MLP/conv layers after them). ``WordEmbedding`` starts random
(trainable); with ``fasttext_path`` (a local ``.vec`` file), or else the DataModule's ``word_vectors``, its rows are
set from fastText once the corpus vocabulary is known: ``init_word_vectors`` runs in the ``setup`` of every component
and system.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import torch
from torch import nn

from hipkit.audio.text import Vocabulary, WordEmbedding, fasttext_dim


class ConditionEncoder(nn.Module):
    """Batch ``word`` (B, T), ``emotion`` (B, T), ``speaker`` (B,) -> (B, T, word_dim + 2 * label_dim)."""

    def __init__(
        self, vocab_size: int, word_dim: int = 300, speakers: int = 30, emotions: int = 8, label_dim: int = 8,
        fasttext_path: Path | None = None,
    ) -> None:
        super().__init__()
        self.words = WordEmbedding(vocab_size, word_dim)
        self.fasttext_path = fasttext_path
        self.emotions = nn.Embedding(emotions, label_dim)
        self.speakers = nn.Embedding(speakers, label_dim)
        self.dim = word_dim + 2 * label_dim

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        for key in ("word", "emotion", "speaker"):
            if key not in batch:
                raise KeyError(f"ConditionEncoder needs batch[{key!r}]; batch has {sorted(batch)}")
        word, emotion, speaker = batch["word"], batch["emotion"], batch["speaker"]
        if word.ndim != 2 or emotion.shape != word.shape or speaker.shape != word.shape[:1]:
            raise ValueError(f"word and emotion must be (B, T) and speaker (B,), got {tuple(word.shape)}, "
                             f"{tuple(emotion.shape)}, {tuple(speaker.shape)}")
        speaker_code = self.speakers(speaker)[:, None].expand(-1, word.shape[1], -1)
        return torch.cat([self.words(word), self.emotions(emotion), speaker_code], dim=-1)


def init_word_vectors(model: nn.Module, vocab: Vocabulary, default_path: Path | None = None) -> None:
    """Load fastText vectors into every trainable word embedding of ``model`` (a ``ConditionEncoder``'s or a text
    encoder's ``words``): from the module's own ``fasttext_path``, else from ``default_path`` when the vector length
    matches (otherwise a warning: the embedding stays random). Frozen, pre-trained stages keep their embeddings."""
    default_dim = None if default_path is None else fasttext_dim(default_path)
    for module in model.modules():
        words = getattr(module, "words", None)
        if not isinstance(words, WordEmbedding) or not words.embedding.weight.requires_grad:
            continue
        own = getattr(module, "fasttext_path", None)
        if own is not None:
            words.load_fasttext(own, vocab)
        elif default_path is not None:
            if default_dim != words.dim:
                warnings.warn(f"{default_path} holds {default_dim}-d vectors but "
                              f"{type(module).__name__} embeds words in {words.dim} dims: its embedding stays random",
                              stacklevel=2)
                continue
            words.load_fasttext(default_path, vocab)
