"""Base class of hipkit's model components (PD, face generator, fusion, decoders, enhancer, FGD autoencoder)."""
import lightning as L


class Component(L.LightningModule):
    """A paper component: a LightningModule that a system assembles, and that can be trained alone where
    the paper trains it alone (then it implements ``training_step``)."""

    def setup(self, stage: str) -> None:
        load_word_vectors(self, stage)


def load_word_vectors(module: L.LightningModule, stage: str) -> None:
    """Before fitting, set fastText word vectors for the DataModule's vocabulary: from each component's
    ``fasttext_path``, else from the DataModule's ``word_vectors`` (the embedded corpus ships one)."""
    from hipkit.components.conditions import init_word_vectors

    datamodule = module.trainer.datamodule if module._trainer is not None else None
    if stage == "fit" and datamodule is not None and hasattr(datamodule, "vocab"):
        init_word_vectors(module, datamodule.vocab, getattr(datamodule, "word_vectors", None))
