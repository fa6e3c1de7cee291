"""Base class of hipkit's model components (PD, face generator, fusion, decoders, enhancer, FGD autoencoder)."""
import lightning as L


class Component(L.LightningModule):
    """A paper component: a LightningModule that a system assembles, and that can be trained alone where
    the paper trains it alone (then it implements ``training_step``)."""
