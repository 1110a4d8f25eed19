"""Running mean/variance observation normaliser (Chan et al.'s parallel update), on any torch device.

Rules that keep constant features finite (ML-Agents' expert-only normaliser):
- the standard deviation is floored at `min_std`, so a column that is constant in every update
  maps to exactly 0 (x = mean), never to ±inf;
- the discriminator's normaliser is fitted to agent samples, optionally plus expert samples, never
  to expert samples alone (gail.py enforces it): a Δg column is 0 in the clip, and stats fitted to
  the clip alone would give it std = min_std and send any agent deviation to the clip bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from .distributed import moments


@dataclass
class NormalizerConfig:
    clip: float  # normalised values are clamped to ±clip
    min_std: float  # floor of the standard deviation, in the feature's units
    max_samples: float  # statistics freeze after this many samples

    def __post_init__(self):
        if self.clip <= 0 or self.min_std <= 0 or self.max_samples <= 0:
            raise ValueError(f"normalizer clip={self.clip}, min_std={self.min_std} and max_samples={self.max_samples} must be > 0")


class Normalizer(nn.Module):
    """(x − mean) / max(std, min_std), clamped to ±clip; statistics in float64 buffers."""

    def __init__(self, size: int, config: NormalizerConfig):
        super().__init__()
        self.clip, self.min_std, self.max_samples = config.clip, config.min_std, config.max_samples
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("var", torch.ones(size, dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor):
        """Merge a batch (..., size) into the statistics, every rank's batch in a multi-process run;
        no host synchronisation."""
        n, batch_mean, batch_var = moments(x.reshape(-1, self.mean.shape[0]).to(torch.float64))
        total = self.count + n
        delta = batch_mean - self.mean
        mean = self.mean + delta * (n / total)
        var = (self.var * self.count + batch_var * n + delta.square() * (self.count * n / total)) / total
        learning = self.count < self.max_samples  # frozen statistics stay put without a host branch
        self.mean.copy_(torch.where(learning, mean, self.mean))
        self.var.copy_(torch.where(learning, var, self.var))
        self.count.copy_(torch.where(learning, total, self.count))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        std = self.var.sqrt().clamp_min(self.min_std)
        return ((x - self.mean.to(x.dtype)) / std.to(x.dtype)).clamp(-self.clip, self.clip)

    def denormalize(self, y: torch.Tensor) -> torch.Tensor:
        """The inverse of forward inside the clip: y · std + mean."""
        return y * self.var.sqrt().clamp_min(self.min_std).to(y.dtype) + self.mean.to(y.dtype)
