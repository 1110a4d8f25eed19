"""Terrain: Perlin-octave heightfields (paper §6, "Rough terrain"), one periodic field shared by all
envs, each env reading it at its own offset."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..kernels import terrain as kernels


@dataclass
class TerrainConfig:
    kind: str = "flat"  # "flat" or "perlin"
    amplitude_m: float = 1.0  # height of the first octave (with the defaults the steepest slopes pass 20°)
    base_frequency: float = 0.1  # 1/m, first octave
    octaves: int = 3
    persistence: float = 0.5  # amplitude ratio between octaves
    size_m: float = 64.0  # the field wraps around after this many metres
    cell_m: float = 0.1
    seed: int = 0

    def __post_init__(self):
        if self.kind not in ("flat", "perlin"):
            raise ValueError(f"terrain kind must be 'flat' or 'perlin', got '{self.kind}'")
        if self.cell_m <= 0 or self.size_m < 2 * self.cell_m:
            raise ValueError(f"terrain cell_m={self.cell_m} and size_m={self.size_m} need 0 < 2·cell <= size")
        if self.octaves < 1 or self.amplitude_m < 0 or self.base_frequency <= 0:
            raise ValueError("terrain needs octaves >= 1, amplitude_m >= 0 and base_frequency > 0")


class Terrain:
    def __init__(self, config: TerrainConfig, num_envs: int, device: str | None = None, first_env: int = 0):
        """`first_env`: the index of this block's first env in a run of several blocks (a rank's
        share of the envs), so that the blocks together stand where one block of them all would."""
        self.config = config
        self.device = str(wp.get_device(device))
        cells = int(round(config.size_m / config.cell_m))
        self.cell = config.cell_m
        self.heights = wp.zeros((cells, cells), dtype=float, device=self.device)
        if config.kind == "perlin":
            periods = max(1, int(round(config.base_frequency * cells * config.cell_m)))
            wp.launch(kernels.perlin_heights, dim=(cells, cells),
                      inputs=[config.seed, config.amplitude_m, periods, config.octaves, config.persistence],
                      outputs=[self.heights], device=self.device)
        rng = np.random.default_rng(config.seed)
        offsets = (rng.uniform(0.0, cells * config.cell_m, (first_env + num_envs, 2))[first_env:] if config.kind == "perlin"
                   else np.zeros((num_envs, 2)))
        self.offsets = wp.array(offsets.astype(np.float32), dtype=wp.vec2, device=self.device)

    def surface(self, points: np.ndarray, per_env: bool = True) -> tuple:
        """Height (m) and normal of the terrain under each point: point i in env i's coordinates
        (per_env) or in the field's own coordinates."""
        n = len(points)
        if per_env and n != self.offsets.shape[0]:
            raise ValueError(f"surface: {n} points for {self.offsets.shape[0]} envs")
        offsets = self.offsets if per_env else wp.zeros(n, dtype=wp.vec2, device=self.device)
        height = wp.zeros(n, dtype=float, device=self.device)
        normal = wp.zeros(n, dtype=wp.vec3, device=self.device)
        wp.launch(kernels.sample_surface, dim=n,
                  inputs=[self.heights, self.cell, offsets, wp.array(np.asarray(points, dtype=np.float32), dtype=wp.vec3, device=self.device)],
                  outputs=[height, normal], device=self.device)
        return height.numpy().astype(np.float64), normal.numpy().astype(np.float64)

    def max_slope_deg(self) -> float:
        """Steepest triangle of the field, in degrees."""
        h = self.heights.numpy().astype(np.float64)
        gx = (np.roll(h, -1, axis=1) - h) / self.cell
        gy = (np.roll(h, -1, axis=0) - h) / self.cell
        return math.degrees(math.atan(float(np.sqrt(gx**2 + gy**2).max())))
