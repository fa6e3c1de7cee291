"""Tiny randomly initialised wav2vec 2.0 models saved with ``save_pretrained``, for the audio encoder tests."""
from pathlib import Path

import torch


def save_tiny_wav2vec2(folder: Path, hidden: int = 32, classifier: bool = False,
                       conv_stride: tuple[int, int] = (5, 2)) -> Path:
    """A 2-layer model (stride 5 * 2 = 10 samples, receptive field 10 + 2 * 5 = 20) of width ``hidden``; with
    ``classifier`` a sequence classifier (4 labels) as speech-emotion models are saved. A larger second
    ``conv_stride`` gives fewer frames (e.g. (5, 64): 320 samples, the base model's 20 ms) for whole-corpus tests."""
    import transformers

    config = transformers.Wav2Vec2Config(
        hidden_size=hidden, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64, conv_dim=(32, 32),
        conv_kernel=(10, 3), conv_stride=conv_stride, num_conv_pos_embeddings=16, num_conv_pos_embedding_groups=2,
        num_labels=4)
    torch.manual_seed(0)
    model = transformers.Wav2Vec2ForSequenceClassification if classifier else transformers.Wav2Vec2Model
    model(config).save_pretrained(folder)
    return folder


def save_tiny_hubert(folder: Path, hidden: int = 24) -> Path:
    """A 2-layer ``HubertModel`` with hubert-large's layout (layer-norm conv front end, stable layer norm) and the
    timing of ``save_tiny_wav2vec2``."""
    import transformers

    config = transformers.HubertConfig(
        hidden_size=hidden, num_hidden_layers=2, num_attention_heads=2, intermediate_size=48, conv_dim=(16, 16),
        conv_kernel=(10, 3), conv_stride=(5, 2), num_conv_pos_embeddings=16, num_conv_pos_embedding_groups=2,
        feat_extract_norm="layer", do_stable_layer_norm=True)
    torch.manual_seed(0)
    transformers.HubertModel(config).save_pretrained(folder)
    return folder
