"""The trained actor of a stored run exported to ONNX or TorchScript.

The actor comes from :func:`lunarexp.stored_run.load_actor`. An export is the
deterministic actor with its observation normaliser inside, as
``runner.get_inference_policy()`` computes it: input the raw ``policy`` observation
(float32, shape (batch, width): ``POLICY_OBS_DIM`` = 66, 3 more with
``env.policy_sees_base_linvel`` and 2 more with the gait clock; layout in
``lunarexp.envs.quadruped_env``), output the 12 actions (the Gaussian's mean; joint
targets are ``env.action_scale x a + q_default``).
"""

from __future__ import annotations

import inspect
import warnings
from pathlib import Path

import torch

from lunarexp.stored_run import StoredRun

FORMATS = ("onnx", "jit")
SUFFIX = {"onnx": ".onnx", "jit": ".pt"}


def export_actor(actor, path: str | Path, fmt: str) -> Path:
    """Write ``actor`` (an rsl-rl MLPModel) as ONNX (input "obs", output "actions", any
    batch size) or TorchScript; returns the path."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: expected one of {FORMATS}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "jit":
        module = torch.jit.script(actor.as_jit().to("cpu").eval())
        module.save(str(path))
        return path
    module = _onnx_module(actor).to("cpu").eval()
    # The TorchScript-based exporter (deprecated since torch 2.9, present in the pinned
    # torch < 2.15): for this MLP it gives the same graph as the dynamo exporter in 0.3 s
    # instead of 6 s, without the dynamo exporter's console noise. Both measured to agree
    # with the torch actor to 3e-7.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(
            module,
            (torch.zeros(1, _input_width(module)),),
            str(path),
            dynamo=False,
            export_params=True,
            opset_version=18,
            input_names=["obs"],
            output_names=["actions"],
            dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}},
        )
    return path


def _input_width(module: torch.nn.Module) -> int:
    """Width of the observation an exported actor takes: its first linear layer's input."""
    return next(m for m in module.modules() if isinstance(m, torch.nn.Linear)).in_features


def _onnx_module(actor) -> torch.nn.Module:
    """``actor.as_onnx()`` across rsl-rl-lib 5.x: 5.5.1 requires a ``verbose`` argument,
    5.5.2 takes none."""
    if "verbose" in inspect.signature(actor.as_onnx).parameters:
        return actor.as_onnx(verbose=False)
    return actor.as_onnx()


def default_export_path(run: StoredRun, fmt: str) -> Path:
    """Default export file: ``<artifact_dir>/export/policy_run<ID>.onnx``, or ``.pt`` for jit."""
    return run.artifact_dir / "export" / f"policy_run{run.id}{SUFFIX[fmt]}"
