"""Base class of hipkit's systems (HIP and the baselines)."""
import lightning as L


class System(L.LightningModule):
    """A full speech-to-motion model assembled from components; trained by ``hipkit fit``."""
