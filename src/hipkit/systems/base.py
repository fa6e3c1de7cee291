"""Base class of hipkit's systems (HIP and the baselines)."""
import lightning as L


class System(L.LightningModule):
    """A full speech-to-motion model assembled from components; trained by ``hipkit fit``."""

    def stages(self) -> dict[str, L.LightningModule]:
        """Components trained before the system, by the name of their constructor argument (e.g. ``pd``, ``face``).

        ``hipkit fit`` trains each one alone (or loads it from the stage cache) before fitting the system, then
        calls ``freeze_stages``.
        """
        return {}

    def freeze_stages(self) -> None:
        """Freeze every pre-trained stage: no gradients, kept in eval mode."""
        for module in self.stages().values():
            module.eval()
            module.requires_grad_(False)

    def train(self, mode: bool = True):
        super().train(mode)
        for module in self.stages().values():
            if not any(p.requires_grad for p in module.parameters()):
                module.eval()
        return self
