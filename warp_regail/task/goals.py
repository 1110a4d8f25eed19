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
    speed: tuple = (0.0, 2.0)  # m/s (§5.1)
    turn_deg: float = 180.0  # the direction of motion is drawn within ±turn_deg of the character's heading
    # Curriculum: over the first curriculum_samples env steps, speed and turn_deg widen linearly to these.
    curriculum_samples: float = 0.0  # 0: no curriculum, speed and turn_deg hold throughout
    final_speed: tuple = (0.0, 2.0)
    final_turn_deg: float = 180.0
    facing_offsets_deg: tuple = (0.0,)  # facing relative to the motion direction, one drawn per goal (§5.2)
    gaze_cone_deg: float = 45.0  # half angle of the gaze cone about the facing direction (§5.3)
    reach_low: tuple = (0.15, -0.45, -0.25)  # hand target box in the heading frame, from the root (m) (§5.4)
    reach_high: tuple = (0.55, 0.05, 0.45)
    resample_seconds: tuple = (2.0, 5.0)  # goals are re-drawn every few seconds (§3.3)

    def __post_init__(self):
        for name in ("speed", "final_speed", "resample_seconds"):
            low, high = getattr(self, name)
            if low > high or low < 0:
                raise ValueError(f"goal range {name}={getattr(self, name)} must be 0 <= min <= max")
        for name in ("turn_deg", "final_turn_deg"):
            if not 0.0 <= getattr(self, name) <= 180.0:
                raise ValueError(f"goal range {name}={getattr(self, name)} must lie in [0, 180]")
        if self.curriculum_samples < 0:
            raise ValueError(f"goal range curriculum_samples={self.curriculum_samples} must be >= 0")
        if not self.facing_offsets_deg:
            raise ValueError("goal range facing_offsets_deg needs at least one offset")
        if not 0.0 <= self.gaze_cone_deg <= 180.0:
            raise ValueError(f"goal range gaze_cone_deg={self.gaze_cone_deg} must lie in [0, 180]")
        if any(lo > hi for lo, hi in zip(self.reach_low, self.reach_high)):
            raise ValueError(f"goal range reach_low={self.reach_low} exceeds reach_high={self.reach_high}")


class GoalSchedule:
    """Draws goals into a `Goals` buffer per env whenever its timer runs out, and sets the first goals
    of envs that were just reset from their state (`reset`)."""

    def __init__(self, goals: Goals, ranges: GoalRanges, seed: int = 0, up=(0.0, 0.0, 1.0)):
        self.goals, self.ranges, self.seed, self.up = goals, ranges, seed, wp.vec3(*up)
        device, n = goals.velocity.device, goals.velocity.shape[0]
        self.timer = wp.zeros(n, dtype=float, device=device)
        self.draws = wp.zeros(n, dtype=int, device=device)
        offsets = np.radians(np.asarray(ranges.facing_offsets_deg, dtype=np.float64)).astype(np.float32)
        self.facing_offsets = wp.array(offsets, dtype=float, device=device)
        self.upright = wp.zeros((n, 1), dtype=wp.transform, device=device)  # headings when no state is given: along x
        self.upright.fill_(wp.transform_identity())
        self.samples = 0.0  # env steps of training so far: where the curriculum stands

    def current_ranges(self) -> tuple:
        """(speed range, turn in rad) at the curriculum's current point."""
        r = self.ranges
        progress = min(self.samples / r.curriculum_samples, 1.0) if r.curriculum_samples > 0 else 0.0
        speed = [a + progress * (b - a) for a, b in zip(r.speed, r.final_speed)]
        return speed, math.radians(r.turn_deg + progress * (r.final_turn_deg - r.turn_deg))

    def update(self, dt: float, link_transform: wp.array | None = None, force: bool = False):
        """Count down the timers and redraw the goals of those that ran out (all with `force`); the
        direction is drawn about each character's heading, from `link_transform` (else the x axis)."""
        r, g = self.ranges, self.goals
        speed, turn = self.current_ranges()
        wp.launch(kernels.sample_goals, dim=self.timer.shape[0],
                  inputs=[self.seed, dt, int(force), wp.vec2(*speed), turn, self.facing_offsets, math.radians(r.gaze_cone_deg),
                          wp.vec3(*r.reach_low), wp.vec3(*r.reach_high), wp.vec2(*r.resample_seconds),
                          self.upright if link_transform is None else link_transform, self.up],
                  outputs=[self.timer, self.draws, g.velocity, g.facing, g.gaze, g.hand], device=self.timer.device)

    def reset(self, reset: wp.array, state, character):
        """First goals of the envs flagged in `reset` (int, nonzero) from the state they start in: Δg = 0."""
        g = self.goals
        wp.launch(kernels.goals_from_state, dim=self.timer.shape[0],
                  inputs=[reset, self.seed, wp.vec2(*self.ranges.resample_seconds), state.link_transform,
                          state.link_linear_velocity, character.head, wp.vec3(*character.gaze_axis),
                          character.hands[0] if character.hands else -1, self.up],
                  outputs=[self.timer, self.draws, g.velocity, g.facing, g.gaze, g.hand], device=self.timer.device)
