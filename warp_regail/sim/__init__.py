"""The physics on the device: `Model` and `State` (Warp arrays), the `Simulator` that allocates
them and records one control step as a pipeline of kernel launches, collision slots, terrain,
projectile throws and kinematics launches. May import assets/, kernels/ and errors; never task/,
learn/, io/ or tools/."""
