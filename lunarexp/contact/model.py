"""The interface every foot-ground contact model gives the environment, and the one place
that chooses the model from ``contact.kind``.

A contact model advances the physics by one control step (it may apply forces between
substeps), reports the per-foot vertical ground force, sinkage and whether a foot reached
the rigid ground under a soil layer, says which geoms carry the sliding friction, and is
told when environments reset. The env never asks which model it holds. A new model is one
module with a :class:`ContactModel` subclass, an entry in :data:`CONTACT_MODELS` and a
preset in ``conf/contact/``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from lunarexp.config import option_value

CONTACT_MODELS: dict[str, str] = {
    "rigid": "lunarexp.contact.rigid:RigidContact",
    "rft": "lunarexp.contact.soft:RFTContact",
    "rft3d": "lunarexp.contact.soft:RFT3DContact",
}
"""``contact.kind`` -> the class implementing it (imported on first use: the RFT model
compiles its kernel when built)."""


class PhysicsView(Protocol):
    """What a contact model may do to the simulation (the env implements it)."""

    num_envs: int

    def foot_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Foot positions (N, 4, 3), rotations (N, 4, 3, 3), linear and angular velocities
        (N, 4, 3), world frame."""

    def ground_under(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Terrain height (...,) and unit normal (..., 3) under world (x, y) points."""

    def apply_foot_wrench(self, wrench: np.ndarray) -> None:
        """Set the external (N, 4, 6) force and torque on the feet for the next substeps."""

    def substep(self) -> None:
        """Advance one physics substep (and sample the joints when measuring)."""

    def advance(self, substeps: int) -> None:
        """Advance several substeps in one call (no sampling between them)."""

    def advance_measured(self, substeps: int) -> np.ndarray:
        """Advance several substeps in one call, sampling the joints after each as
        ``substep`` does; returns each substep's foot normal forces on MuJoCo's rigid
        ground, (N, substeps, 4), N."""

    def foot_touch_n(self) -> np.ndarray:
        """(N, 4) normal force of each foot on MuJoCo's rigid ground, N."""


@dataclass
class ContactStep:
    """What one control step of contact produced, per env and foot."""

    foot_normal_force_n: np.ndarray
    """(N, 4) vertical ground force, N, averaged over the substeps where measured."""
    foot_sinkage_m: np.ndarray | None
    """(N, 4) deepest penetration into the soil, m; None without a soil layer."""
    foot_bottomed: np.ndarray
    """(N, 4) the foot touched the rigid ground under the soil layer."""


class ContactModel:
    """Base class: rigid-ground defaults (no soil, friction on the feet)."""

    kind = "rigid"
    granular = False
    """True for a model with a soil layer (sinkage defined, soil surface above terrain)."""

    def __init__(self, contact_cfg, robot_cfg, num_envs: int, threads: int = 0) -> None:
        self.cfg = contact_cfg
        self.num_envs = int(num_envs)
        self.threads = int(threads)
        """Threads the model's own kernels may use (``runtime.sim_threads``; 0 = all cores)."""

    @property
    def soil_offset_m(self) -> float:
        """Height of the surface the robot stands on above the terrain (the rigid ground)."""
        return 0.0

    @property
    def foot_visual_mesh(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(vertices, faces) drawn as the foot, or None for the collision sphere."""
        return None

    def initial_friction(self, rng: np.random.Generator) -> np.ndarray:
        """(N,) sliding friction of each environment at start-up."""
        raise NotImplementedError

    def friction_geoms(self, info) -> tuple[np.ndarray, np.ndarray]:
        """(geoms that carry the friction, the other side of the pair). MuJoCo takes the
        larger coefficient of a pair, so the other side is set to 0."""
        return info.foot_geoms, info.ground_geoms

    def reset(self, env_ids: np.ndarray, rng: np.random.Generator) -> None:
        """These environments were reset (forget per-foot state, redraw parameters)."""

    def step(self, view: PhysicsView, substeps: int, measure: bool) -> ContactStep:
        """Advance ``substeps`` physics substeps; ``measure``: with the joints sampled after
        each (evaluation)."""
        raise NotImplementedError


def contact_class(kind) -> type[ContactModel]:
    """The class of ``contact.kind`` (an enum member or its value)."""
    key = option_value(kind)
    if key not in CONTACT_MODELS:
        raise KeyError(
            f"contact.kind {key!r}: no such contact model (known: {', '.join(CONTACT_MODELS)})"
        )
    module, _, name = CONTACT_MODELS[key].partition(":")
    return getattr(importlib.import_module(module), name)


def is_granular(cfg) -> bool:
    """Whether the config's contact model has a soil layer (soft runs train from a rigid
    twin, start the terrain curriculum later, record sinkage). ``cfg``: a composed config
    or any mapping of the same shape, e.g. a run's stored config."""
    return contact_class(cfg["contact"]["kind"]).granular


def trains_soil_phase(cfg) -> bool:
    """Whether the run trains as a soil phase (from its rigid twin, on the soil phase's
    schedule and command draw): a granular run, or a rigid one with
    ``curriculum.soil_phase_on_rigid`` (the budget-matched rigid control). ``cfg`` as for
    :func:`is_granular`."""
    curriculum = cfg.get("curriculum") or {}
    return is_granular(cfg) or bool(curriculum.get("soil_phase_on_rigid", False))


def make_contact(cfg, num_envs: int) -> ContactModel:
    """The contact model of a composed config, for ``num_envs`` environments."""
    return contact_class(cfg.contact.kind)(
        cfg.contact, cfg.robot, num_envs, threads=int(cfg.runtime.sim_threads)
    )
