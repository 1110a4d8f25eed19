"""Goal sampling and schedules: ranges as configuration, the draws in a Warp kernel."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from .features import Goals
from ..kernels import goals as kernels


@dataclass
class GoalRanges:
    speed: tuple = (0.0, 2.0)  # m/s, in any horizontal direction (§5.1)
    facing_offsets_deg: tuple = (0.0,)  # facing relative to the motion direction, one drawn per goal (§5.2)
    gaze_cone_deg: float = 45.0  # half angle of the gaze cone about the facing direction (§5.3)
    reach_low: tuple = (0.15, -0.45, -0.25)  # hand target box in the heading frame, from the root (m) (§5.4)
    reach_high: tuple = (0.55, 0.05, 0.45)
    resample_seconds: tuple = (2.0, 5.0)  # goals are re-drawn every few seconds (§3.3)

    def __post_init__(self):
        for name in ("speed", "resample_seconds"):
            low, high = getattr(self, name)
            if low > high or low < 0:
                raise ValueError(f"goal range {name}={getattr(self, name)} must be 0 <= min <= max")
        if not self.facing_offsets_deg:
            raise ValueError("goal range facing_offsets_deg needs at least one offset")
        if not 0.0 <= self.gaze_cone_deg <= 180.0:
            raise ValueError(f"goal range gaze_cone_deg={self.gaze_cone_deg} must lie in [0, 180]")
        if any(lo > hi for lo, hi in zip(self.reach_low, self.reach_high)):
            raise ValueError(f"goal range reach_low={self.reach_low} exceeds reach_high={self.reach_high}")


class GoalSchedule:
    """Draws goals into a `Goals` buffer: all at reset, and per env whenever its timer runs out."""

    def __init__(self, goals: Goals, ranges: GoalRanges, seed: int = 0):
        self.goals, self.ranges, self.seed = goals, ranges, seed
        device, n = goals.velocity.device, goals.velocity.shape[0]
        self.timer = wp.zeros(n, dtype=float, device=device)
        self.draws = wp.zeros(n, dtype=int, device=device)
        offsets = np.radians(np.asarray(ranges.facing_offsets_deg, dtype=np.float64)).astype(np.float32)
        self.facing_offsets = wp.array(offsets, dtype=float, device=device)

    def update(self, dt: float, force: bool = False):
        r, g = self.ranges, self.goals
        wp.launch(kernels.sample_goals, dim=self.timer.shape[0],
                  inputs=[self.seed, dt, int(force), wp.vec2(*r.speed), self.facing_offsets, math.radians(r.gaze_cone_deg),
                          wp.vec3(*r.reach_low), wp.vec3(*r.reach_high), wp.vec2(*r.resample_seconds)],
                  outputs=[self.timer, self.draws, g.velocity, g.facing, g.gaze, g.hand], device=self.timer.device)
