"""FGD on BEAT v1 (BEAT v1's ``test.py``): Fréchet distance of autoencoder features of 34/10 windows."""
from __future__ import annotations

import torch
from torch import nn
from torchmetrics import Metric

from hipkit.metrics.frechet import frechet_distance_from_statistics
from hipkit.metrics.modes import check_mode
from hipkit.metrics.windows import beat_windows


class FGD(Metric):
    """Fréchet Gesture Distance of generated vs real **normalised** poses, encoded by a frozen motion encoder.

    ``update(pred, target)``: pred and target (B, T, 141) normalised whole sequences (test batches are B = 1
    whole files); every sequence is cut into ``(T - window) // stride + 1`` windows (34/10 as BEAT's test), encoded
    with ``encoder.encode`` (or ``encoder(x)``) to (N, D), and accumulated as float64 feature sums and
    outer-product sums, so memory is constant and DDP merging (``"sum"``) is exact.

    The encoder (e.g. ``FGDAutoencoder`` with ``load_official``) is **not** a registered submodule: it is absent
    from the metric's (and its owner's) ``state_dict``, so checkpoints stay small and strict loading is unaffected;
    it is moved lazily to the device of the inputs. It is put in eval mode with gradients off.

    ``reset_real_features=False`` keeps the real statistics across ``reset()`` (e.g. validation epochs on fixed
    ground truth); ``update(pred)`` then needs no target.
    """

    higher_is_better = False
    is_differentiable = False
    full_state_update = False

    def __init__(
        self,
        encoder: nn.Module,
        window: int = 34,
        stride: int = 10,
        mode: str = "official",
        reset_real_features: bool = True,
        chunk: int = 1024,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        check_mode(mode)
        dim = getattr(encoder, "num_features", None)
        if not isinstance(dim, int):
            raise ValueError("the FGD encoder needs an int `num_features` attribute (its feature width)")
        object.__setattr__(self, "_encoder", encoder.eval().requires_grad_(False))
        self.window, self.stride, self.mode, self.chunk, self.num_features = window, stride, mode, chunk, dim
        self.reset_real_features = reset_real_features
        for side in ("real", "fake"):
            self.add_state(f"{side}_sum", torch.zeros(dim, dtype=torch.float64), dist_reduce_fx="sum")
            self.add_state(f"{side}_outer", torch.zeros(dim, dim, dtype=torch.float64), dist_reduce_fx="sum")
            self.add_state(f"{side}_n", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")

    @torch.no_grad()
    def features(self, sequences: torch.Tensor) -> torch.Tensor:
        """sequences (B, T, D) -> features (B · N_windows, num_features) float64."""
        if sequences.ndim != 3:
            raise ValueError(f"FGD expects (B, T, D) sequences, got shape {tuple(sequences.shape)}")
        windows = torch.cat([beat_windows(seq, self.window, self.stride) for seq in sequences])
        encoder = self._encoder.to(windows.device).eval()
        encode = getattr(encoder, "encode", encoder)
        feats = torch.cat([encode(part) for part in windows.float().split(self.chunk)])
        if feats.shape[1] != self.num_features:
            raise ValueError(f"encoder returned {feats.shape[1]} features, its num_features says {self.num_features}")
        return feats.double()

    def _accumulate(self, side: str, feats: torch.Tensor) -> None:
        setattr(self, f"{side}_sum", getattr(self, f"{side}_sum") + feats.sum(0))
        setattr(self, f"{side}_outer", getattr(self, f"{side}_outer") + feats.T @ feats)
        setattr(self, f"{side}_n", getattr(self, f"{side}_n") + feats.shape[0])

    def update(self, pred: torch.Tensor, target: torch.Tensor | None = None) -> None:
        if target is not None and pred.shape[2:] != target.shape[2:]:
            raise ValueError(f"FGD: pred {tuple(pred.shape)} and target {tuple(target.shape)} differ in pose width")
        self._accumulate("fake", self.features(pred))
        if target is not None:
            self._accumulate("real", self.features(target))

    def reset(self) -> None:
        if self.reset_real_features:
            return super().reset()
        kept = {name: getattr(self, name) for name in ("real_sum", "real_outer", "real_n")}
        super().reset()
        for name, value in kept.items():
            setattr(self, name, value)

    def _statistics(self, side: str) -> tuple[torch.Tensor, torch.Tensor]:
        n = getattr(self, f"{side}_n")
        if n < 2:
            raise ValueError(f"FGD needs at least 2 {side} windows for a covariance, got {int(n)}")
        mean = getattr(self, f"{side}_sum") / n
        cov = (getattr(self, f"{side}_outer") - n * torch.outer(mean, mean)) / (n - 1)
        return mean, cov

    def compute(self) -> torch.Tensor:
        (mean_r, cov_r), (mean_f, cov_f) = self._statistics("real"), self._statistics("fake")
        value = frechet_distance_from_statistics(
            mean_f.cpu().numpy(), cov_f.cpu().numpy(), mean_r.cpu().numpy(), cov_r.cpu().numpy(), mode=self.mode
        )
        return torch.tensor(value, dtype=torch.float64)
