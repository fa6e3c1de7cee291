"""The embedded corpus' stand-in for pre-trained fastText vectors: ``word_vectors(seed)`` -> {word: (300,) float32}.

HIP (like BEAT's baselines) embeds the transcript with fastText vectors (crawl-300d-2M), in which words of related
meaning lie close together; that is what lets a model trained on a few hours generalise a gesture from one keyword
to the others of its kind. fastText cannot be downloaded here, and the embedded corpus is too small to learn 382 word
embeddings from scratch (most keywords occur once or twice in its training split). So the corpus ships vectors with
the one property of fastText that matters for it: each word is ``0.8 c + 0.6 u``, ``c`` the unit centroid of its
class (function word, content word, deictic / iconic / metaphoric keyword) and ``u`` a unit vector of its own
(cosine 0.64 within a class, ~0 across). Written by ``synthesize`` as ``<corpus>/word_vectors.vec`` in fastText's
text format; ``BeatDataModule.word_vectors`` defaults to that file, and loads it exactly as it would load the real
fastText file given for BEAT.
"""
from __future__ import annotations

import numpy as np

from .lexicon import CONTENT_WORDS, FUNCTION_WORDS, KEYWORDS

DIM = 300  # fastText's
CLASS_WEIGHT, WORD_WEIGHT = 0.8, 0.6  # 0.8^2 + 0.6^2 = 1: unit-norm vectors


def word_classes() -> dict[str, list[str]]:
    """Class name -> the words of that class, in lexicon order."""
    classes = {"function": FUNCTION_WORDS, "content": CONTENT_WORDS, **KEYWORDS}
    return {name: [word.text for word in words] for name, words in classes.items()}


def _unit(rng: np.random.Generator) -> np.ndarray:
    vector = rng.standard_normal(DIM)
    return vector / np.linalg.norm(vector)


def word_vectors(seed: int) -> dict[str, np.ndarray]:
    """Every vocabulary word -> its (300,) float32 vector; the same seed gives the same vectors."""
    rng = np.random.default_rng([seed, DIM])
    vectors = {}
    for words in word_classes().values():
        centroid = _unit(rng)
        for word in words:
            vectors[word] = (CLASS_WEIGHT * centroid + WORD_WEIGHT * _unit(rng)).astype(np.float32)
    return vectors
