"""fastText vectors named in a recipe are loaded into trainable word embeddings once the corpus vocabulary is known."""
from types import SimpleNamespace

import torch

from hipkit.audio.text import Vocabulary
from hipkit.components.fusion import FusionNet


def write_vec(path, vectors):
    lines = [f"{len(vectors)} 3"] + [f"{word} " + " ".join(str(v) for v in values) for word, values in vectors.items()]
    path.write_text("\n".join(lines) + "\n")


def test_setup_loads_fasttext_rows_of_found_words_and_skips_frozen_modules(tmp_path):
    vec = tmp_path / "words.vec"
    write_vec(vec, {"hello": [1.0, 2.0, 3.0], "unused": [9.0, 9.0, 9.0]})
    vocab = Vocabulary(["hello", "world"])
    fusion = FusionNet(audio_dim=4, vocab_size=8, word_dim=3, fasttext_path=vec)
    before = fusion.conditions.words.embedding.weight.detach().clone()
    fusion._trainer = SimpleNamespace(datamodule=SimpleNamespace(vocab=vocab))
    fusion.setup("fit")
    after = fusion.conditions.words.embedding.weight
    hello = vocab.index("hello")
    assert torch.equal(after[hello], torch.tensor([1.0, 2.0, 3.0]))
    unchanged = [i for i in range(8) if i != hello]
    assert torch.equal(after[unchanged], before[unchanged])

    frozen = FusionNet(audio_dim=4, vocab_size=8, word_dim=3, fasttext_path=vec).requires_grad_(False)
    kept = frozen.conditions.words.embedding.weight.clone()
    frozen._trainer = SimpleNamespace(datamodule=SimpleNamespace(vocab=vocab))
    frozen.setup("fit")
    assert torch.equal(frozen.conditions.words.embedding.weight, kept)
