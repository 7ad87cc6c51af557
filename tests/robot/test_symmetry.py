"""Mirror symmetries of the robot: involutions, a mirrored physical state gives the
mirrored observations, a group-averaged policy is equivariant, rsl-rl's augmentation."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from lunarexp.config import compose
from lunarexp.envs import make_env
from lunarexp.robot.symmetry import (
    MIRRORS,
    augmentation,
    joint_permutation,
    mirror_critic_obs,
    mirror_group,
    mirror_joints,
    mirror_policy_obs,
)

MIRROR_NAMES = list(MIRRORS)


@pytest.mark.parametrize("mirror", MIRROR_NAMES)
def test_each_mirror_is_an_involution(mirror):
    g = torch.Generator().manual_seed(0)
    policy, linvel, critic, joints = (torch.randn(5, d, generator=g) for d in (66, 69, 48, 12))
    torch.testing.assert_close(mirror_policy_obs(mirror_policy_obs(policy, mirror), mirror), policy)
    torch.testing.assert_close(mirror_policy_obs(mirror_policy_obs(linvel, mirror), mirror), linvel)
    torch.testing.assert_close(mirror_critic_obs(mirror_critic_obs(critic, mirror), mirror), critic)
    torch.testing.assert_close(mirror_joints(mirror_joints(joints, mirror), mirror), joints)


def test_left_right_swaps_left_and_right_legs_and_flips_hip_yaw():
    source, sign = joint_permutation("left_right")
    # legs fl, rl, rr, fr: fl <-> fr (0 <-> 3), rl <-> rr (1 <-> 2); (yaw, pitch, knee) signs.
    assert source == [9, 10, 11, 6, 7, 8, 3, 4, 5, 0, 1, 2]
    assert sign == [-1.0, 1.0, 1.0] * 4


def _mirror_state(env, src: int, dst: int, mirror: str) -> None:
    """Writes into env dst the mirror image of env src's physical state and inputs."""
    m = np.array(MIRRORS[mirror])
    info = env.info
    qpos, qvel = env.qpos, env.qvel
    qpos[dst, :3] = m * qpos[src, :3]
    w, xyz = qpos[src, 3], qpos[src, 4:7]
    qpos[dst, 3], qpos[dst, 4:7] = w, -m * xyz  # R' = M R M = R(M a, -angle)
    qvel[dst, :3] = m * qvel[src, :3]  # world-frame linear velocity: a vector
    qvel[dst, 3:6] = -m * qvel[src, 3:6]  # body-frame angular velocity: -M w
    as_t = torch.as_tensor
    qpos[dst, info.qpos_joints] = mirror_joints(as_t(qpos[src, info.qpos_joints]), mirror).numpy()
    qvel[dst, info.qvel_joints] = mirror_joints(as_t(qvel[src, info.qvel_joints]), mirror).numpy()
    env.actions[dst] = mirror_joints(as_t(env.actions[src]), mirror).numpy()
    c = env.commands[src]
    env.commands[dst] = [m[0] * c[0], m[1] * c[1], -c[2]]
    env.angvel_hist[dst] = -m * env.angvel_hist[src]


@pytest.mark.parametrize("linvel", [False, True], ids=["report_obs", "with_linvel"])
@pytest.mark.parametrize("mirror", MIRROR_NAMES)
def test_a_mirrored_physical_state_gives_the_mirrored_observations(mirror, linvel):
    env = make_env(
        compose(["scale=smoke", "terrain=flat", f"env.policy_sees_base_linvel={linvel}"]),
        num_envs=2,
        seed=0,
    )
    rng = np.random.default_rng(1)
    info = env.info
    quat = rng.normal(size=4)
    env.qpos[0, 3:7] = quat / np.linalg.norm(quat)
    env.qpos[0, :3] = [0.3, -0.7, 0.25]
    env.qpos[0, info.qpos_joints] = rng.uniform(info.q_min, info.q_max)
    env.qvel[0] = rng.normal(size=env.qvel.shape[1])
    env.actions[0] = rng.normal(size=12)
    env.commands[0] = [0.3, -0.1, 0.2]
    env.angvel_hist[0] = rng.normal(size=env.angvel_hist.shape[1:])
    _mirror_state(env, 0, 1, mirror)
    env._compute_state()
    obs = env._observations()
    assert obs["policy"].shape[1] == (69 if linvel else 66)
    torch.testing.assert_close(obs["policy"][1], mirror_policy_obs(obs["policy"][0], mirror))
    torch.testing.assert_close(obs["critic"][1], mirror_critic_obs(obs["critic"][0], mirror))


def test_a_group_averaged_policy_gives_the_mirrored_action_of_a_mirrored_state():
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(66, 32), torch.nn.ELU(), torch.nn.Linear(32, 12))
    group = mirror_group(tuple(MIRROR_NAMES))
    assert len(group) == 4

    def apply(fn, x, g):
        for m in g:
            x = fn(x, m)
        return x

    def symmetric(o):  # every reflection is its own inverse and the group is abelian
        return sum(
            apply(mirror_joints, net(apply(mirror_policy_obs, o, g)), g) for g in group
        ) / len(group)

    obs = torch.randn(8, 66)
    for mirror in MIRROR_NAMES:
        torch.testing.assert_close(
            symmetric(mirror_policy_obs(obs, mirror)), mirror_joints(symmetric(obs), mirror)
        )


def test_augmentation_stacks_the_batch_and_its_mirror_images():
    obs = TensorDict({"policy": torch.randn(3, 66), "critic": torch.randn(3, 48)}, batch_size=[3])
    actions = torch.randn(3, 12)
    aug_obs, aug_actions = augmentation(("left_right",))(obs=obs, actions=actions)
    assert aug_obs.batch_size[0] == 6 and aug_actions.shape == (6, 12)
    torch.testing.assert_close(aug_obs["policy"][:3], obs["policy"])
    torch.testing.assert_close(
        aug_obs["critic"][3:], mirror_critic_obs(obs["critic"], "left_right")
    )
    torch.testing.assert_close(aug_actions[3:], mirror_joints(actions, "left_right"))
    augment = augmentation(("left_right", "front_back"))
    assert augment(obs=None, actions=actions)[1].shape == (12, 12)


@pytest.mark.parametrize("mirror", MIRROR_NAMES)
def test_mirrored_joint_angles_put_the_feet_at_the_mirrored_places(mirror):
    # Physical check of the joint mapping (the test above only checks the observation
    # layout): forward kinematics of the mirrored state puts foot k at M x (foot of k's
    # mirror leg). A wrong yaw or pitch sign moves the feet elsewhere.
    import mujoco

    from lunarexp.robot.model import LEGS
    from lunarexp.robot.symmetry import _LEG_MIRROR

    env = make_env(compose(["scale=smoke", "terrain=flat"]), num_envs=2, seed=0)
    rng = np.random.default_rng(2)
    env.qpos[0, :3] = [0.1, 0.2, 0.4]
    quat = rng.normal(size=4)
    env.qpos[0, 3:7] = quat / np.linalg.norm(quat)
    env.qpos[0, env.info.qpos_joints] = rng.uniform(env.info.q_min, env.info.q_max)
    _mirror_state(env, 0, 1, mirror)
    env.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    feet = env.foot_positions_w()
    m = np.array(MIRRORS[mirror])
    for k, leg in enumerate(LEGS):
        other = LEGS.index(_LEG_MIRROR[mirror][leg])
        np.testing.assert_allclose(feet[1, k], m * feet[0, other], atol=1e-9)


def test_the_simulation_keeps_a_mirrored_pair_mirrored():
    # Equivariance of the physics itself: two robots started as mirror images, driven by
    # mirrored actions at the same friction, stay mirror images (up to round-off).
    env = make_env(compose(["scale=smoke", "terrain=flat"]), num_envs=2, seed=0)
    env.set_friction(0.6)
    env.reset()
    _mirror_state(env, 0, 1, "left_right")
    rng = np.random.default_rng(3)
    for _ in range(25):
        a = rng.normal(scale=0.5, size=12)
        actions = torch.as_tensor(
            np.stack([a, mirror_joints(torch.as_tensor(a), "left_right").numpy()]),
            dtype=torch.float32,
        )
        obs, _, dones, _ = env.step(actions)
        assert not dones.any()
    torch.testing.assert_close(
        obs["policy"][1], mirror_policy_obs(obs["policy"][0], "left_right"), atol=2e-3, rtol=0
    )


def test_symmetric_training_runs_and_logs_the_mirror_loss(tmp_path):
    from lunarexp.train.trainer import Trainer

    class Rows:
        def __init__(self):
            self.extra = []

        def start(self, *a):
            pass

        def record(self, rec):
            self.extra.append(dict(rec.extra))

        def close(self):
            pass

    cfg = compose(
        [
            "scale=smoke",
            "scale.num_envs=4",
            "ppo.num_steps_per_env=4",
            "scale.iterations=2",
            "runtime.progress=false",
            "ppo.symmetry=[left_right,front_back]",
            "ppo.symmetry_mirror_loss_coeff=0.5",
        ]
    )
    rows = Rows()
    Trainer(cfg, tmp_path, sinks=[rows]).train()
    assert len(rows.extra) == 2 and all(np.isfinite(r["loss_symmetry"]) for r in rows.extra)


def test_unknown_mirror_is_refused_at_start_up():
    from lunarexp.config import ConfigError

    with pytest.raises(ConfigError, match="ppo.symmetry .*distinct mirrors among left_right"):
        compose(["ppo.symmetry=[up_down]"])


def test_symmetry_with_the_gait_clock_is_refused_at_start_up():
    from lunarexp.config import ConfigError

    with pytest.raises(ConfigError, match="ppo.symmetry .*gait clock"):
        compose(["ppo.symmetry=[left_right]", "+reward.weights.gait_phase=1.0"])
    compose(["ppo.symmetry=[left_right]", "+reward.weights.gait_phase=0.0"])  # clock off: fine


def test_the_config_schema_names_exactly_the_mirrors_that_have_maps():
    # The validator reads the names from the schema, the maps live here: they must agree.
    from lunarexp.config.schema import Mirror

    assert set(MIRRORS) == {m.value for m in Mirror}
