"""fastText vectors named in a recipe are loaded into trainable word embeddings once the corpus vocabulary is known."""
from types import SimpleNamespace

import pytest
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


def test_datamodule_vectors_initialise_embeddings_without_their_own_path(tmp_path):
    from hipkit.components.text_tcn import TextEncoderTCN

    vec = tmp_path / "corpus.vec"
    write_vec(vec, {"hello": [1.0, 2.0, 3.0]})
    vocab = Vocabulary(["hello", "world"])
    data = SimpleNamespace(vocab=vocab, word_vectors=vec)
    text = TextEncoderTCN(vocab_size=8, word_dim=3, hidden=4, levels=1, out_dim=2)
    text._trainer = SimpleNamespace(datamodule=data)
    text.setup("fit")
    assert torch.equal(text.words.embedding.weight[vocab.index("hello")], torch.tensor([1.0, 2.0, 3.0]))

    own = tmp_path / "own.vec"
    write_vec(own, {"hello": [4.0, 5.0, 6.0]})
    fusion = FusionNet(audio_dim=4, vocab_size=8, word_dim=3, fasttext_path=own)  # its own file wins
    fusion._trainer = SimpleNamespace(datamodule=data)
    fusion.setup("fit")
    assert torch.equal(fusion.conditions.words.embedding.weight[vocab.index("hello")], torch.tensor([4.0, 5.0, 6.0]))

    narrow = FusionNet(audio_dim=4, vocab_size=8, word_dim=2)
    kept = narrow.conditions.words.embedding.weight.detach().clone()
    narrow._trainer = SimpleNamespace(datamodule=data)
    with pytest.warns(UserWarning, match="3-d vectors but ConditionEncoder embeds words in 2 dims"):
        narrow.setup("fit")
    assert torch.equal(narrow.conditions.words.embedding.weight, kept)
