"""File formats and what they describe, with no device: the MJCF subset read into a `Character`,
rotations, numpy kinematics of a character, and reference clips (`motion/`: our clip format and its
checks, DeepMimic and BVH import, BVH export). May import `warp_regail.errors` and itself only:
nothing of sim/, task/, learn/, io/, tools/ and no kernels."""
