"""A 1-D VQ-VAE over pose sequences (a layout group, or the whole pose): the motion tokeniser of TalkSHOW and EMAGE.

Pose (B, T, D) -> encoder (strided 1-D convs, T / f) -> z_e (B, T / f, C) -> ``VectorQuantizer`` (nearest of K codes)
-> decoder (nearest x2 upsampling + convs) -> (B, T, D). D is the width of the encoded ``group`` of the pose layout
``layout`` (``hipkit.data.layout``; BEAT: body 27, hands 114, whole 141; BEAT2: upper 78, hands 180, whole 333).

Official sizes (``VQVAE1D`` defaults are small enough for a CPU):

- TalkSHOW (Yi et al. 2023, yhw-yhw/TalkSHOW ``nets/spg/vqvae_1d.py``, ``nets/smplx_body_vq.py``): one VQ-VAE for
  the body, one for the hands; ``hidden=1024, code_dim=64, codes=2048, downsample=4``, 2 residual layers per stack,
  beta 0.25, decay 0.99, epsilon 1e-5, Adam lr 1e-4, loss L1 + commitment + L1 of the first differences.
- EMAGE (Liu et al. 2024, PantoMatrix/PantoMatrix ``scripts/EMAGE_2024``, ``cnn_vqvae_*_30.yaml``): one VQ-VAE per
  part (upper, hands, lower, face), ``codes=256, code_dim=256, hidden=256, downsample=1`` (``VQVAEConvZero`` keeps
  the frame rate), lr 3e-4. Its face VQ encodes the jaw joint and the 100 FLAME expressions: ``group="jaw"`` with
  ``face_dim=100`` appends ``batch["face"]`` to the group's channels (``inputs``).

Choices and fidelity notes:

- Quantiser as TalkSHOW's ``VectorQuantizerEMA`` (VQ-VAE, van den Oord et al. 2017, appendix; VQ-VAE-2): codes by
  squared L2, straight-through gradients, commitment loss beta * mean (z_e - sg(e))^2, codebook by EMA (no codebook
  loss), Xavier-uniform initial codebook, bias-corrected averages (see ``VectorQuantizer``). EMAGE's VQ-VAEs learn
  their codebook by gradient (codebook + commitment loss); hipkit uses the EMA quantiser for both.
- Dead-code restart (Jukebox, Dhariwal et al. 2020) is hipkit's addition; neither release restarts codes.
  ``restart_threshold=0`` turns it off.
- Networks (widths as TalkSHOW's, layers hipkit's own): encoder Conv1d k3 to hidden / f, then per halving
  [residual stack, Conv1d k4 stride 2 doubling the width, LeakyReLU 0.2], residual stack, Conv1d 1x1 to C;
  the decoder mirrors it with nearest x2 upsampling + Conv1d k3 halving the width. A residual stack is
  ``residual_layers`` TCN blocks (``hipkit.components.tcn.TemporalBlock``, kernel 3, dilations 1, 2, ...).
  TalkSHOW's layers have BatchNorm and transposed-conv upsampling; here there is no normalisation, so training and
  evaluation compute the same function (``decode(encode(x))`` is ``forward``'s reconstruction).
- Loss: L1 reconstruction (TalkSHOW's; robust to the outlying channels of normalised poses) + ``velocity_weight``
  x L1 of the first time differences (TalkSHOW's, weight 1) + the commitment loss, on the normalised pose.
- EMA statistics are per process: under DDP, torch's default ``broadcast_buffers`` copies rank 0's codebook to the
  other ranks before each forward, so rank 0's batches drive the codebook.
"""
from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from hipkit.components.base import Component
from hipkit.components.tcn import TemporalBlock
from hipkit.data.layout import pose_layout


def perplexity(indices: torch.Tensor, codes: int) -> torch.Tensor:
    """exp(-sum_k p_k log p_k) of the code usage p of ``indices`` (any shape) over ``codes`` codes: K when all are
    used equally, 1 when one is."""
    p = torch.bincount(indices.flatten(), minlength=codes).float() / indices.numel()
    return torch.exp(-torch.xlogy(p, p).sum())


class VectorQuantizer(nn.Module):
    """Nearest-code quantiser with an EMA codebook and dead-code restart: z_e (B, T', C) -> e (B, T', C).

    In training, after quantising, with counts n_k and sums s_k of the batch's vectors assigned to code k (t-th
    update, decay d, rate r_t = (1 - d) / (1 - d^t), so r_1 = 1):
    N_k <- N_k + r_t (n_k - N_k), m_k <- m_k + r_t (s_k - m_k) (``cluster_size``, ``embed_sum``; equal to averages
    started at zero and divided by 1 - d^t, as TalkSHOW's), then Laplace smoothing
    N~_k = (N_k + eps) / (sum N + K eps) * sum N and e_k = m_k / N~_k. Restart: every code whose N_k (its mean
    per-batch usage) is then below ``restart_threshold`` becomes one of the batch's encoder outputs, drawn uniformly
    with replacement by torch's global generator, with N_k = 1 and m_k = that vector (as if it alone had chosen the
    code in every batch). On the first update this re-initialises every code the batch left unused.
    """

    def __init__(self, codes: int, code_dim: int, beta: float = 0.25, decay: float = 0.99, epsilon: float = 1e-5,
                 restart_threshold: float = 1.0) -> None:
        super().__init__()
        if not 0.0 <= decay < 1.0 or restart_threshold < 0:
            raise ValueError(f"VectorQuantizer needs 0 <= decay < 1 and restart_threshold >= 0, got decay={decay}, "
                             f"restart_threshold={restart_threshold}")
        self.codes, self.code_dim, self.beta, self.decay = codes, code_dim, beta, decay
        self.epsilon, self.restart_threshold = epsilon, restart_threshold
        self.register_buffer("codebook", nn.init.xavier_uniform_(torch.empty(codes, code_dim)))  # (K, C)
        self.register_buffer("cluster_size", torch.zeros(codes))  # N (K,)
        self.register_buffer("embed_sum", torch.zeros(codes, code_dim))  # m (K, C)
        self.register_buffer("updates", torch.zeros((), dtype=torch.long))  # t

    def nearest(self, z: torch.Tensor) -> torch.Tensor:
        """(..., C) -> indices (...) of the codes nearest in squared L2 (ties: the lowest index)."""
        if z.shape[-1] != self.code_dim:
            raise ValueError(f"VectorQuantizer: z_e must be (..., {self.code_dim}), got {tuple(z.shape)}")
        flat = z.reshape(-1, self.code_dim)
        distances = (flat.pow(2).sum(1, keepdim=True) - 2 * flat @ self.codebook.t()
                     + self.codebook.pow(2).sum(1))  # (N, K)
        return distances.argmin(dim=1).reshape(z.shape[:-1])

    def lookup(self, indices: torch.Tensor) -> torch.Tensor:
        """Indices (...) -> code vectors (..., C)."""
        return F.embedding(indices, self.codebook)

    def forward(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """z_e (B, T', C) -> straight-through quantised (B, T', C), indices (B, T'), and ``commit`` (beta-weighted),
        ``perplexity`` of this batch's codes, ``restarted`` (codes restarted by this call; 0 outside training)."""
        indices = self.nearest(z)
        e = self.lookup(indices)
        commit = self.beta * F.mse_loss(z, e.detach())
        restarted = torch.zeros((), dtype=torch.long, device=z.device)
        if self.training:
            restarted = self.update(z.detach().reshape(-1, self.code_dim), indices.flatten())
        stats = {"commit": commit, "perplexity": perplexity(indices, self.codes), "restarted": restarted}
        return z + (e - z).detach(), indices, stats

    @torch.no_grad()
    def update(self, flat: torch.Tensor, indices: torch.Tensor) -> torch.Tensor:
        """One EMA step and restart (class docstring) from vectors (N, C) assigned to ``indices`` (N,); returns the
        number of codes restarted."""
        self.updates += 1
        rate = (1 - self.decay) / (1 - self.decay ** self.updates.item())
        one_hot = F.one_hot(indices, self.codes).type_as(flat)  # (N, K)
        self.cluster_size.lerp_(one_hot.sum(0), rate)
        self.embed_sum.lerp_(one_hot.t() @ flat, rate)
        total = self.cluster_size.sum()
        smoothed = (self.cluster_size + self.epsilon) / (total + self.codes * self.epsilon) * total
        self.codebook.copy_(self.embed_sum / smoothed[:, None])
        dead = (self.cluster_size < self.restart_threshold).nonzero().flatten()
        if len(dead):
            chosen = flat[torch.randint(0, flat.shape[0], (len(dead),), device=flat.device)]
            self.codebook[dead] = chosen
            self.embed_sum[dead] = chosen
            self.cluster_size[dead] = 1.0
        return torch.tensor(len(dead), device=flat.device)


def residual_stack(width: int, layers: int) -> nn.Sequential:
    """``layers`` residual TCN blocks of kernel 3, dilations 1, 2, ... (B, W, T) -> (B, W, T)."""
    return nn.Sequential(*[TemporalBlock(width, width, 3, 2**i, 0.0) for i in range(layers)])


def downsampling_layers(hidden: int, downsample: int, residual_layers: int) -> list[nn.Module]:
    """Per halving, [residual stack, Conv1d k4 stride 2 doubling the width, LeakyReLU 0.2]: (B, hidden / f, T) ->
    (B, hidden, T / f) for f = ``downsample`` (a power of 2 dividing ``hidden``), as a list to put in a Sequential."""
    halvings = int(math.log2(downsample))
    widths = [hidden // 2 ** (halvings - i) for i in range(halvings + 1)]  # hidden / f ... hidden
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-1], widths[1:]):
        layers += [residual_stack(a, residual_layers), nn.Conv1d(a, b, 4, stride=2, padding=1), nn.LeakyReLU(0.2)]
    return layers


def code_frames(frames: int, downsample: int, owner: str) -> int:
    """The longest multiple of ``downsample`` up to ``frames`` (the frames whole codes cover); ValueError naming
    ``owner`` when there is none."""
    whole = frames // downsample * downsample
    if whole == 0:
        raise ValueError(f"{owner}: clips of {frames} frames are shorter than the down-sampling factor {downsample}; "
                         "use longer clips")
    return whole


class VQVAE1D(Component):
    """VQ-VAE of a pose layout's group: pose (B, T, D) <-> codes (B, T / downsample) of a ``codes``-entry codebook."""

    def __init__(self, layout: str = "beat", group: str | list[str] | None = None, hidden: int = 128,
                 code_dim: int = 32, codes: int = 256, downsample: int = 4, residual_layers: int = 2,
                 beta: float = 0.25, decay: float = 0.99, restart_threshold: float = 1.0,
                 velocity_weight: float = 1.0, lr: float = 1e-4, face_dim: int = 0) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.layout = pose_layout(layout)
        halvings = int(math.log2(downsample)) if downsample >= 1 else -1
        if 2**halvings != downsample or hidden % downsample:
            raise ValueError(f"VQVAE1D: downsample must be a power of 2 (1, 2, 4, ...) dividing hidden, got "
                             f"downsample={downsample}, hidden={hidden}")
        names = [] if group is None else [group] if isinstance(group, str) else list(group)
        if unknown := [name for name in names if name not in self.layout.groups]:
            raise ValueError(f"VQVAE1D: group {unknown[0]!r} is not a group of layout {self.layout.name!r}; "
                             f"its groups: {', '.join(self.layout.groups)} (or None for the whole pose)")
        columns = np.sort(np.concatenate([self.layout.groups[n] for n in names])) if names else np.arange(
            self.layout.dim)
        self.register_buffer("columns", torch.from_numpy(columns), persistent=False)
        if face_dim < 0:
            raise ValueError(f"VQVAE1D: face_dim must be >= 0 (face channels after the group's), got {face_dim}")
        self.face_dim = face_dim
        self.dim, self.downsample = len(columns) + face_dim, downsample
        self.velocity_weight, self.lr = velocity_weight, lr
        widths = [hidden // 2 ** (halvings - i) for i in range(halvings + 1)]  # hidden / f ... hidden
        self.encoder = nn.Sequential(nn.Conv1d(self.dim, widths[0], 3, padding=1),
                                     *downsampling_layers(hidden, downsample, residual_layers),
                                     residual_stack(hidden, residual_layers), nn.Conv1d(hidden, code_dim, 1))
        decoder: list[nn.Module] = [nn.Conv1d(code_dim, hidden, 1), residual_stack(hidden, residual_layers)]
        for a, b in zip(widths[:0:-1], widths[-2::-1]):
            decoder += [nn.Upsample(scale_factor=2, mode="nearest"), nn.Conv1d(a, b, 3, padding=1), nn.LeakyReLU(0.2),
                        residual_stack(b, residual_layers)]
        self.decoder = nn.Sequential(*decoder, nn.Conv1d(widths[0], self.dim, 3, padding=1))
        self.quantizer = VectorQuantizer(codes, code_dim, beta, decay, restart_threshold=restart_threshold)

    def group_channels(self, pose: torch.Tensor) -> torch.Tensor:
        """A layout pose (..., layout.dim) -> the encoded group's channels (..., D), in vector order."""
        if pose.shape[-1] != self.layout.dim:
            raise ValueError(f"VQVAE1D: batch['pose'] must be (B, T, {self.layout.dim}) for layout "
                             f"{self.layout.name!r}, got {tuple(pose.shape)}")
        return pose[..., self.columns]

    def inputs(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """A batch -> the encoded channels (B, T, D): the group's channels of batch["pose"], then with ``face_dim``
        the face channels batch["face"] (B, T, face_dim)."""
        channels = self.group_channels(batch["pose"])
        if not self.face_dim:
            return channels
        face = batch["face"]
        if face.shape != (*channels.shape[:2], self.face_dim):
            raise ValueError(f"VQVAE1D: batch['face'] must be (B, T, face_dim={self.face_dim}) with the pose's B, T = "
                             f"{tuple(channels.shape[:2])}, got {tuple(face.shape)}")
        return torch.cat([channels, face], dim=-1)

    def _latent(self, pose: torch.Tensor) -> torch.Tensor:
        """Pose (B, T, D) -> z_e (B, T / f, C)."""
        if pose.ndim != 3 or pose.shape[-1] != self.dim:
            raise ValueError(f"VQVAE1D: pose must be (B, T, {self.dim}), got {tuple(pose.shape)}")
        if pose.shape[1] % self.downsample:
            raise ValueError(f"VQVAE1D: T={pose.shape[1]} frames is not a multiple of the down-sampling factor "
                             f"{self.downsample}; crop or pad the clip")
        return self.encoder(pose.transpose(1, 2)).transpose(1, 2)

    def _reconstruct(self, quantised: torch.Tensor) -> torch.Tensor:
        """(B, T / f, C) -> (B, T, D)."""
        return self.decoder(quantised.transpose(1, 2)).transpose(1, 2)

    def encode(self, pose: torch.Tensor) -> torch.Tensor:
        """Pose (B, T, D), T a multiple of ``downsample`` -> code indices (B, T / downsample)."""
        return self.quantizer.nearest(self._latent(pose))

    def decode(self, indices: torch.Tensor) -> torch.Tensor:
        """Code indices (B, T') -> pose (B, T' * downsample, D)."""
        return self._reconstruct(self.quantizer.lookup(indices))

    def forward(self, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Pose (B, T, D) -> reconstruction (B, T, D), indices (B, T / f), the quantiser's losses and statistics."""
        quantised, indices, stats = self.quantizer(self._latent(pose))
        return self._reconstruct(quantised), indices, stats

    def loss(self, pose: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Pose (B, T, D) -> total loss and its terms ``rec`` (L1), ``velocity``, ``commit``, and ``perplexity``."""
        reconstruction, _, stats = self(pose)
        error = reconstruction - pose
        terms = {"rec": error.abs().mean(), "velocity": error.diff(dim=1).abs().mean(), "commit": stats["commit"],
                 "perplexity": stats["perplexity"]}
        return terms["rec"] + self.velocity_weight * terms["velocity"] + terms["commit"], terms

    def _step(self, batch: dict[str, torch.Tensor], stage: str) -> torch.Tensor:
        pose = self.inputs(batch)
        loss, terms = self.loss(pose)
        names = {"rec": "vq_rec", "velocity": "vq_velocity", "commit": "vq_commit", "perplexity": "perplexity"}
        self.log_dict({f"{stage}/{names[k]}": v for k, v in terms.items()} | {f"{stage}/loss": loss},
                      batch_size=pose.shape[0], sync_dist=stage != "train")
        return loss

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "val")

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.lr)


class WindowVQVAE1D(VQVAE1D):
    """``VQVAE1D`` that trains on windows of any length: each batch's clips are cropped to their first
    floor(T / downsample) x downsample frames (BEAT's 34-frame windows -> 32)."""

    def _step(self, batch: dict[str, torch.Tensor], stage: str) -> torch.Tensor:
        frames = code_frames(batch["pose"].shape[1], self.downsample, type(self).__name__)
        return super()._step({**batch, "pose": batch["pose"][:, :frames]}, stage)
