import math

import pytest
import torch

from hipkit.audio.text import EOS, PAD, SOS, UNK, Vocabulary, WordEmbedding, read_fasttext_vectors


def test_specials_are_beat_ids():
    assert (PAD, SOS, EOS, UNK) == (0, 1, 2, 3)


def test_build_applies_beat_punctuation_rule_sorted_and_case_kept():
    vocab = Vocabulary.build([["so,", "Hello", "world."], ["hello", "so", " ", "", "?"]])
    assert vocab.words == ["Hello", "hello", "so", "world"]
    assert len(vocab) == 8
    assert vocab.index("Hello") == 4
    assert vocab.index("so!") == vocab.index("so") == 6
    assert vocab.index("missing") == UNK
    assert vocab.word(7) == "world" and vocab.word(0) == "<PAD>"


def test_constructor_rejects_duplicates_and_blanks():
    with pytest.raises(ValueError, match="twice"):
        Vocabulary(["a", "a"])
    with pytest.raises(ValueError, match="blank"):
        Vocabulary(["a", " b"])


def test_save_load_round_trip_and_bad_file(tmp_path):
    vocab = Vocabulary(["ça", "va", "yes"])
    vocab.save(tmp_path / "vocab.json")
    assert Vocabulary.load(tmp_path / "vocab.json") == vocab
    assert [p.name for p in tmp_path.iterdir()] == ["vocab.json"]
    (tmp_path / "bad.json").write_text('{"words": ["a"]}')
    with pytest.raises(ValueError, match="bad.json.*not a hipkit vocabulary"):
        Vocabulary.load(tmp_path / "bad.json")


def _write_vec(path, rows, dim):
    path.write_text(f"{len(rows)} {dim}\n" + "".join(f"{w} {' '.join(map(str, v))}\n" for w, v in rows))


def test_fasttext_init_sets_found_words_and_random_rest(tmp_path):
    vocab = Vocabulary(["hello", "so", "world"])
    _write_vec(tmp_path / "v.vec", [("the", [9, 9, 9, 9]), ("world", [1, 2, 3, 4]), ("hello", [0.5, 0, 0, -1])], 4)
    emb = WordEmbedding(len(vocab), dim=4, fasttext_path=tmp_path / "v.vec", vocab=vocab)
    w = emb.embedding.weight
    assert emb.found_words == 2
    assert torch.equal(w[vocab.index("world")], torch.tensor([1.0, 2, 3, 4]))
    assert torch.equal(w[vocab.index("hello")], torch.tensor([0.5, 0, 0, -1]))
    out = emb(torch.tensor([[vocab.index("world"), PAD]]))
    assert out.shape == (1, 2, 4) and torch.equal(out[0, 0], w[6])
    assert w.requires_grad
    vocab.save(tmp_path / "vocab.json")
    from_path = WordEmbedding(len(vocab), dim=4, fasttext_path=tmp_path / "v.vec", vocab=tmp_path / "vocab.json")
    assert torch.equal(from_path.embedding.weight, w)


def test_random_init_std_is_one_over_sqrt_dim_and_freeze():
    emb = WordEmbedding(2000, dim=100, freeze=True)
    assert emb.embedding.weight.std().item() == pytest.approx(1 / math.sqrt(100), rel=0.02)
    assert not emb.embedding.weight.requires_grad


def test_fasttext_errors_name_file_and_line(tmp_path):
    vocab = Vocabulary(["hello"])
    _write_vec(tmp_path / "dim.vec", [("hello", [1, 2])], 2)
    with pytest.raises(ValueError, match="dim.vec: vectors have dim 2, the embedding expects 4"):
        read_fasttext_vectors(tmp_path / "dim.vec", vocab, 4)
    (tmp_path / "short.vec").write_text("1 3\nhello 1 2\n")
    with pytest.raises(ValueError, match="short.vec:2: 'hello' has 2 values, expected 3"):
        read_fasttext_vectors(tmp_path / "short.vec", vocab, 3)
    (tmp_path / "nohead.vec").write_text("hello 1 2 3\n")
    with pytest.raises(ValueError, match="first line"):
        read_fasttext_vectors(tmp_path / "nohead.vec", vocab, 3)
    with pytest.raises(ValueError, match="raise vocab_size"):  # more words than rows (more rows than words is fine)
        WordEmbedding(len(vocab) - 1, dim=3, fasttext_path=tmp_path / "short.vec", vocab=vocab)
    with pytest.raises(ValueError, match="Vocabulary"):
        WordEmbedding(10, dim=3, fasttext_path=tmp_path / "short.vec")
