"""lunarexp-export: the exported actor (normaliser inside) reproduces the policy's actions
on observations recorded by stepping the environment with that policy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

TINY = [
    "contact=rigid",
    "scale.num_envs=4",
    "scale.iterations=1",
    "ppo.num_steps_per_env=4",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "runtime.progress=false",
]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """(database URL, run id, actor, recorded observations (N, 66), its actions (N, 12))."""
    from lunarexp.config import compose
    from lunarexp.db import open_db
    from lunarexp.envs import make_env
    from lunarexp.pipeline import run_experiment
    from lunarexp.stored_run import load_actor, load_run

    root = tmp_path_factory.mktemp("export")
    url = f"sqlite:///{root}/runs.db"
    engine = open_db(url)
    try:
        run = run_experiment(
            compose([f"db.url={url}", f"results_dir={root}/results", *TINY]), engine=engine
        )
        actor, _ = load_actor(load_run(engine, run.id))
    finally:
        engine.dispose()
    env = make_env(compose(TINY), num_envs=4, seed=3)
    obs, _ = env.reset()
    recorded, actions = [], []
    with torch.inference_mode():
        for _ in range(75):  # 4 envs x 75 steps = 300 observations
            a = actor(obs)
            recorded.append(obs["policy"].clone())
            actions.append(a.clone())
            obs, *_ = env.step(a)
    return url, run.id, actor, torch.cat(recorded), torch.cat(actions).numpy()


def test_trained_normaliser_is_not_the_identity(trained):
    _, _, actor, _, _ = trained
    # One iteration of observations moved its statistics: exporting without it would differ.
    assert actor.obs_normalization
    assert actor.obs_normalizer._mean.abs().max() > 1e-3


@pytest.mark.parametrize("fmt", ["onnx", "jit"])
def test_export_reproduces_the_policys_actions(trained, tmp_path, fmt, capsys):
    from lunarexp.cli.export import main

    url, run_id, _, obs, expected = trained
    out = tmp_path / f"policy.{fmt}"
    assert main(["--db", url, "--run", str(run_id), "--format", fmt, "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    x = obs.numpy().astype(np.float32)
    assert x.shape == (300, 66)
    if fmt == "onnx":
        import onnxruntime

        session = onnxruntime.InferenceSession(str(out), providers=["CPUExecutionProvider"])
        got = session.run(["actions"], {"obs": x})[0]
    else:
        with torch.inference_mode():
            got = torch.jit.load(str(out))(torch.from_numpy(x)).numpy()
    assert got.shape == (300, 12)
    err = float(np.abs(got - expected).max())
    print(f"{fmt}: max |action - policy action| = {err:.2g}")
    assert err < 1e-5


def test_export_of_a_missing_run_exits_4(trained, capsys):
    from lunarexp.cli.export import main

    url, *_ = trained
    assert main(["--db", url, "--run", "999", "--format", "onnx"]) == 4
    assert "no run 999" in capsys.readouterr().err


class _ActorWithVerbose(torch.nn.Module):
    """rsl-rl-lib 5.5.1's signature: ``as_onnx(self, verbose)``, no default."""

    def as_onnx(self, verbose):
        assert verbose is False
        return torch.nn.Linear(66, 12)


class _ActorWithoutVerbose(torch.nn.Module):
    """rsl-rl-lib 5.5.2's signature: ``as_onnx(self)``."""

    def as_onnx(self):
        return torch.nn.Linear(66, 12)


@pytest.mark.parametrize("actor_cls", [_ActorWithVerbose, _ActorWithoutVerbose])
def test_onnx_export_works_with_either_rsl_rl_as_onnx_signature(actor_cls, tmp_path):
    onnxruntime = pytest.importorskip("onnxruntime")
    from lunarexp.export import export_actor

    path = export_actor(actor_cls(), tmp_path / "a.onnx", "onnx")
    session = onnxruntime.InferenceSession(str(path))
    (out,) = session.run(None, {"obs": np.zeros((3, 66), np.float32)})
    assert out.shape == (3, 12)


class _ClockActor(torch.nn.Module):
    """An actor of a run with the gait clock: 66 + 2 observations."""

    def as_onnx(self):
        return torch.nn.Sequential(torch.nn.Identity(), torch.nn.Linear(68, 12))


def test_onnx_export_takes_the_actors_own_observation_width(tmp_path):
    onnxruntime = pytest.importorskip("onnxruntime")
    from lunarexp.export import export_actor

    session = onnxruntime.InferenceSession(
        str(export_actor(_ClockActor(), tmp_path / "c.onnx", "onnx"))
    )
    assert session.get_inputs()[0].shape[1] == 68
    (out,) = session.run(None, {"obs": np.zeros((2, 68), np.float32)})
    assert out.shape == (2, 12)
