"""The ReGAIL task on top of the simulator: the vectorised `Env` (actions to servos, resets,
terminations), goal schedules, and the feature pipeline (relative observations Φ, goal deviations
Δg, rewards, the expert's features from the clip). May import sim/, assets/, kernels/ and errors;
never learn/, io/ or tools/."""
