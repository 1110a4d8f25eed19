"""bench physics: the per-stage profile and the fallen state."""

import pytest

from warp_regail.tools.bench import bench_physics, profile_table

pytestmark = pytest.mark.pipeline  # the profile is one row per pipeline stage


def test_profile_covers_every_stage_and_fallen_characters_carry_more_contacts(device):
    standing = bench_physics("humanoid", device, envs=2, seconds=0.2, contacts=True, profile=True)
    fallen = bench_physics("humanoid", device, envs=2, seconds=0.2, contacts=True, state="fallen", profile=True)
    for run in (standing, fallen):
        profile = run["profile"]
        assert {"stable_pd", "constraint_response", "contact_rows", "link_velocities"} <= set(profile)
        assert {"projected_gauss_seidel", "projected_gauss_seidel_block"} & set(profile)  # the thread or the block PGS
        assert profile["joint_limit_rows"]["launches"] == 2  # the solve runs twice per substep
        assert profile["link_velocities"]["launches"] == 1 / run["substeps"]  # once per control step
        assert all(stage["us_per_substep"] > 0.0 for stage in profile.values())
        assert abs(sum(stage["share"] for stage in profile.values()) - 1.0) < 1e-6
        assert "total" in profile_table(profile)
    assert standing["state"] == "standing" and fallen["state"] == "fallen"
    assert fallen["contacts_per_env"] > 1.5 * standing["contacts_per_env"]  # lying on the ground: many more rows


def test_block_pgs_is_benched_and_profiled_as_its_own_stage(device):
    run = bench_physics("humanoid", device, envs=2, seconds=0.1, contacts=True, profile=True, pgs="block")
    assert run["pgs"] == "block" and run["env_substeps_per_s"] > 0.0
    assert "projected_gauss_seidel_block" in run["profile"] and "projected_gauss_seidel" not in run["profile"]
