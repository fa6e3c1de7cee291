"""Transcript words -> ids -> vectors: the corpus ``Vocabulary`` and the trainable ``WordEmbedding``.

BEAT's rules (``build_vocab.py``; docs/FORMATS.md section 4.2):

- specials PAD 0, SOS 1, EOS 2, UNK 3; an unknown word maps to UNK;
- the vocabulary is built over the TextGrids of train, val and test, with ``, . ? !`` replaced by spaces;
- words are **not** lowercased (BEAT does not lowercase either);
- fastText vectors for the words, N(0, 1/sqrt(dim)) for the specials; the embedding is trained (not frozen).

Fidelity notes (deviations from BEAT, all deliberate):

- BEAT replaces punctuation by spaces but neither strips nor splits, so ``"hello,"`` is indexed as ``"hello "``,
  a different entry from ``"hello"``; and its lookup does not apply the replacement, so punctuated marks become
  UNK at lookup time. Here ``normalize`` strips the result and is applied both when building and when looking up,
  so ``"hello,"`` and ``"hello"`` share one id.
- BEAT also indexes blank marks (``" "``, which its reader maps to PAD); blank words are skipped here.
- BEAT numbers words in ``os.listdir`` order (not reproducible); here words are sorted, so ids do not depend
  on file order.
- BEAT initialises from the fastText ``.bin`` model (``get_word_vector``, subword vectors cover OOV words); here
  the init reads the text ``.vec`` format, so words missing from it get the same N(0, 1/sqrt(dim)) init as
  the specials.
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterable
from pathlib import Path

import torch
from torch import nn

from hipkit.atomic import atomic_write_text

PAD, SOS, EOS, UNK = 0, 1, 2, 3
SPECIALS = ("<PAD>", "<SOS>", "<EOS>", "<UNK>")
_PUNCTUATION = ",.?!"
_FORMAT = "hipkit-vocabulary-v1"


class Vocabulary:
    """Word <-> id table; ids 0..3 are the specials, ``words[i]`` has id ``i + 4``."""

    def __init__(self, words: list[str]) -> None:
        self.words = list(words)
        self._ids = {}
        for i, word in enumerate(self.words):
            if not word or word != word.strip() or word in SPECIALS:
                raise ValueError(f"Vocabulary word {word!r} is blank, padded with spaces or a special token name")
            if word in self._ids:
                raise ValueError(f"Vocabulary word {word!r} appears twice")
            self._ids[word] = i + len(SPECIALS)

    @staticmethod
    def normalize(word: str) -> str:
        """BEAT's rule: ``, . ? !`` -> spaces; then stripped (see the module's fidelity notes)."""
        for mark in _PUNCTUATION:
            word = word.replace(mark, " ")
        return word.strip()

    @classmethod
    def build(cls, transcripts: Iterable[Iterable[str]]) -> Vocabulary:
        """All distinct normalised, non-blank words of the transcripts (one word list per file), sorted."""
        found = {cls.normalize(word) for words in transcripts for word in words}
        found.discard("")
        return cls(sorted(found))

    def index(self, word: str) -> int:
        """Id of the normalised word; UNK (3) when it is not in the vocabulary."""
        return self._ids.get(self.normalize(word), UNK)

    def word(self, index: int) -> str:
        """Inverse of ``index`` for ids in ``range(len(self))`` (specials give their names)."""
        if not 0 <= index < len(self):
            raise IndexError(f"word id {index} outside 0..{len(self) - 1}")
        return SPECIALS[index] if index < len(SPECIALS) else self.words[index - len(SPECIALS)]

    def __len__(self) -> int:
        return len(SPECIALS) + len(self.words)

    def __contains__(self, word: str) -> bool:
        return self.normalize(word) in self._ids

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Vocabulary) and self.words == other.words

    def save(self, path: str | Path) -> None:
        """Write JSON atomically (temp file in the same folder, then ``os.replace``)."""
        atomic_write_text(path, json.dumps({"format": _FORMAT, "specials": list(SPECIALS), "words": self.words},
                                           ensure_ascii=False))

    @classmethod
    def load(cls, path: str | Path) -> Vocabulary:
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as error:
            raise ValueError(f"{path}: cannot read a vocabulary JSON ({error})") from error
        if not isinstance(data, dict) or data.get("format") != _FORMAT or not isinstance(data.get("words"), list):
            raise ValueError(f"{path}: not a hipkit vocabulary (expected keys format={_FORMAT!r} and words)")
        if data.get("specials") != list(SPECIALS):
            raise ValueError(f"{path}: specials {data.get('specials')} differ from {list(SPECIALS)}")
        return cls(data["words"])


def _header_dim(line: str, path: str | Path) -> int:
    """The vector length of a fastText ``.vec`` file from its first line ``<count> <dim>``."""
    header = line.split()
    if len(header) != 2 or not all(h.isdigit() for h in header):
        raise ValueError(f"{path}: first line must be '<count> <dim>' (fastText .vec), got {' '.join(header)!r}")
    return int(header[1])


def fasttext_dim(path: str | Path) -> int:
    """The vector length stated on the first line (``<count> <dim>``) of a fastText ``.vec`` file."""
    with Path(path).open(encoding="utf-8", errors="replace") as f:
        return _header_dim(f.readline(), path)


def read_fasttext_vectors(path: str | Path, vocab: Vocabulary, dim: int) -> dict[int, torch.Tensor]:
    """Vectors of the vocabulary's words from a fastText ``.vec`` text file (first line ``count dim``).

    Returns ``{word id: (dim,) float32}`` for the words found (matched after ``Vocabulary.normalize``; the first
    occurrence wins). Only lines of wanted words are parsed, so a 2M-word file streams in one pass.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"fastText vectors {path} not found")
    found: dict[int, torch.Tensor] = {}
    with path.open(encoding="utf-8", errors="replace") as f:
        found_dim = _header_dim(f.readline(), path)
        if found_dim != dim:
            raise ValueError(f"{path}: vectors have dim {found_dim}, the embedding expects {dim}")
        for line_number, line in enumerate(f, start=2):
            word, _, values = line.rstrip("\n").partition(" ")
            index = vocab.index(word)
            if index < len(SPECIALS) or index in found:
                continue
            try:
                vector = torch.tensor([float(v) for v in values.split()], dtype=torch.float32)
            except ValueError as error:
                raise ValueError(f"{path}:{line_number}: bad number in the vector of {word!r}") from error
            if vector.numel() != dim:
                raise ValueError(f"{path}:{line_number}: {word!r} has {vector.numel()} values, expected {dim}")
            found[index] = vector
    return found


class WordEmbedding(nn.Module):
    """Word ids ``(B, T)`` int64 -> vectors ``(B, T, dim)``; trainable unless ``freeze``.

    Every row starts as N(0, 1/sqrt(dim)) (BEAT's init of specials); with ``fasttext_path`` and ``vocab`` the rows
    of words found in the ``.vec`` file are overwritten by their fastText vectors. ``vocab`` may be a
    ``Vocabulary`` or the path of its JSON (``Vocabulary.save``), so YAML configs can name it.
    """

    def __init__(
        self,
        vocab_size: int,
        dim: int = 300,
        freeze: bool = False,
        fasttext_path: str | Path | None = None,
        vocab: Vocabulary | str | Path | None = None,
        seed: int = 0,
    ) -> None:
        super().__init__()
        if vocab_size < len(SPECIALS) or dim <= 0:
            raise ValueError(f"WordEmbedding needs vocab_size >= {len(SPECIALS)} and dim > 0, got {vocab_size}, {dim}")
        generator = torch.Generator().manual_seed(seed)
        weight = torch.randn(vocab_size, dim, generator=generator) / math.sqrt(dim)
        self.embedding = nn.Embedding.from_pretrained(weight, freeze=freeze)
        self.found_words = 0
        if fasttext_path is not None:
            if isinstance(vocab, (str, Path)):
                vocab = Vocabulary.load(vocab)
            if vocab is None:
                raise ValueError("fastText init needs the corpus Vocabulary (object or JSON path)")
            self.load_fasttext(fasttext_path, vocab)

    @torch.no_grad()
    def load_fasttext(self, path: str | Path, vocab: Vocabulary) -> int:
        """Overwrite the rows of the words found in a fastText ``.vec`` file; returns how many were found."""
        if len(vocab) > self.embedding.num_embeddings:
            raise ValueError(f"the vocabulary has {len(vocab)} words but the embedding only "
                             f"{self.embedding.num_embeddings} rows: raise vocab_size")
        found = read_fasttext_vectors(path, vocab, self.dim)
        for index, vector in found.items():
            self.embedding.weight[index] = vector
        self.found_words = len(found)
        return self.found_words

    @property
    def dim(self) -> int:
        return self.embedding.embedding_dim

    def forward(self, words: torch.Tensor) -> torch.Tensor:
        return self.embedding(words)
