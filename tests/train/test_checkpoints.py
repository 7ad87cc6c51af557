"""Checkpoint files: written atomically, a torn one detected and skipped on resume for the
previous one, and a checkpoint of another robot or observation layout refused with one
line naming the file."""

from __future__ import annotations

import os

import pytest
import torch

from lunarexp.config import compose
from lunarexp.train.checkpoints import (
    InterfaceMismatchError,
    TornCheckpointError,
    checkpoint_path,
    interface_difference,
    list_checkpoints,
    load_checkpoint,
    read_checkpoint,
    readable_checkpoints,
    save_checkpoint,
)
from lunarexp.train.trainer import Trainer

TINY = [
    "scale=smoke",
    "scale.num_envs=2",
    "ppo.num_steps_per_env=2",
    "ppo.save_interval=2",
    "scale.iterations=4",
    "runtime.progress=false",
]


def _cfg(*overrides):
    return compose([*TINY, *overrides])


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """(folder, trainer result) of a 4-iteration training: checkpoints 2 (the save
    interval, and the transfer iteration: 800 of 2000, scaled to 4 and rounded) and 4."""
    folder = tmp_path_factory.mktemp("ckpt")
    result = Trainer(_cfg(), folder).train()
    return folder, result


def test_training_leaves_whole_checkpoints_and_no_temporary_file(trained):
    folder, _ = trained
    assert sorted(list_checkpoints(folder)) == [2, 4]
    assert not list((folder / "checkpoints").glob("*.tmp"))
    state = read_checkpoint(checkpoint_path(folder, 4))
    assert state["iter"] == 4
    interface = state["infos"]["interface"]
    # 66 policy inputs, 48 critic inputs, 12 joint targets (lunarexp.envs.quadruped_env)
    assert interface["observations"] == {"policy": 66, "critic": 48}
    assert interface["actions"] == 12
    assert interface["robot"]["name"] == "magnecko_like"


def test_a_save_reaches_the_disk_before_its_rename(tmp_path, trained, monkeypatch):
    folder, result = trained
    order = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (order.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace", lambda a, b: (order.append("replace"), real_replace(a, b)))

    class Runner:  # save_checkpoint reads alg.save() only
        class alg:  # noqa: N801
            @staticmethod
            def save():
                return read_checkpoint(checkpoint_path(folder, 4))

    save_checkpoint(Runner, tmp_path, 7, {})
    # the file's data, the rename, then the folder entry
    assert order == ["fsync", "replace", "fsync"]
    assert read_checkpoint(checkpoint_path(tmp_path, 7))["iter"] == 7


@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.999])
def test_a_checkpoint_cut_short_is_a_torn_checkpoint_naming_the_file(tmp_path, trained, keep):
    data = checkpoint_path(trained[0], 4).read_bytes()
    torn = tmp_path / "model_4.pt"
    torn.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(TornCheckpointError, match=f"checkpoint {torn} is unreadable") as info:
        read_checkpoint(torn)
    assert "\n" not in str(info.value)


def test_a_file_of_another_kind_is_no_checkpoint(tmp_path):
    other = tmp_path / "model_3.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(TornCheckpointError, match="is not a lunarexp checkpoint"):
        read_checkpoint(other)


def test_readable_checkpoints_are_newest_first_with_the_torn_ones_as_errors(tmp_path, trained):
    for k in (2, 4):
        path = checkpoint_path(tmp_path, k)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(checkpoint_path(trained[0], k).read_bytes())
    newest = checkpoint_path(tmp_path, 4)
    newest.write_bytes(newest.read_bytes()[:1000])
    found = [
        (k, isinstance(state, TornCheckpointError))
        for k, _, state in readable_checkpoints(tmp_path)
    ]
    assert found == [(4, True), (2, False)]


def test_a_resume_skips_a_torn_newest_checkpoint_for_the_previous_one(tmp_path, trained):
    for k in (2, 4):
        path = checkpoint_path(tmp_path, k)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(checkpoint_path(trained[0], k).read_bytes())
    newest = checkpoint_path(tmp_path, 4)
    newest.write_bytes(newest.read_bytes()[:5000])
    said = []
    result = Trainer(_cfg(), tmp_path, say=said.append).train()
    assert result.start_iteration == 2 and result.iterations == 4
    assert len(said) == 1
    assert said[0].startswith(f"warning: checkpoint {newest} is unreadable")
    assert said[0].endswith("skipping model_4.pt, resuming from model_2.pt")
    assert read_checkpoint(newest)["iter"] == 4, "iteration 4 trained again and saved whole"


def test_interface_difference_names_the_first_differing_key():
    stored = {"robot": {"name": "a", "thigh_m": 0.22}, "observations": {"policy": 66}}
    assert interface_difference(stored, stored) is None
    assert (
        interface_difference(stored, {"robot": {"name": "a", "thigh_m": 0.25}})
        == "robot.thigh_m=0.25 (the checkpoint has 0.22)"
    )
    assert (
        interface_difference(stored, {"observations": {"policy": 69}})
        == "observations.policy=69 (the checkpoint has 66)"
    )
    # A key that one side lacks (a robot key added to the schema since) is no difference.
    assert interface_difference(stored, {"robot": {"name": "a", "thigh_m": 0.22, "new": 1}}) is None


def _runner(cfg):
    from lunarexp.envs import make_training_env
    from lunarexp.train.checkpoints import policy_interface
    from lunarexp.train.trainer import make_runner

    env = make_training_env(cfg)
    return make_runner(env, cfg), policy_interface(cfg, env.get_observations(), env.num_actions)


def test_a_checkpoint_of_another_robot_is_refused_naming_the_file_and_the_key(trained):
    runner, interface = _runner(_cfg("robot.thigh_m=0.25"))
    path = checkpoint_path(trained[0], 4)
    with pytest.raises(InterfaceMismatchError) as info:
        load_checkpoint(runner, path, interface)
    assert str(info.value) == (
        f"checkpoint {path} holds a policy of another robot or observation layout: "
        "robot.thigh_m=0.25 (the checkpoint has 0.22)"
    )


def test_a_checkpoint_of_another_observation_layout_is_refused_even_without_its_record(
    tmp_path, trained
):
    runner, interface = _runner(_cfg("env.policy_sees_base_linvel=true"))
    with pytest.raises(InterfaceMismatchError, match=r"env\.policy_sees_base_linvel=True"):
        load_checkpoint(runner, checkpoint_path(trained[0], 4), interface)
    # A checkpoint written before interfaces were recorded: its tensors' shapes decide.
    state = read_checkpoint(checkpoint_path(trained[0], 4))
    del state["infos"]["interface"]
    old = tmp_path / "model_4.pt"
    torch.save(state, old)
    with pytest.raises(InterfaceMismatchError) as info:
        load_checkpoint(runner, old, interface)
    assert str(info.value).startswith(
        f"checkpoint {old}: its actor tensor obs_normalizer._mean has shape (1, 66), "
        "this run's (1, 69)"
    )
