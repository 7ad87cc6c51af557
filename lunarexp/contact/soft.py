"""RFT contact inside the batched environment: per-substep wrenches on the feet.

Bookkeeping only; the physics is the RFT kernel ``lunarexp.contact.rft_kernel`` with the
rest state of ``lunarexp.contact.rest`` (one stick anchor per env x foot). The soil
surface lies ``contact.soil_depth_m`` above the terrain (the rigid fallback ground, which
MuJoCo's collision handles); its local plane under each foot comes from the terrain query
at the foot's (x, y).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from lunarexp.contact.foot_mesh import hemisphere_foot, load_foot_mesh, mesh_faces
from lunarexp.contact.model import ContactModel, ContactStep
from lunarexp.contact.rest import RestState, compile_rest
from lunarexp.contact.rft3d_kernel import compile_kernel3d, rft3d_foot_wrenches_packed
from lunarexp.contact.rft_kernel import (
    RFTParams,
    compile_kernel,
    pack_faces,
    rft_foot_wrenches_packed,
)
from lunarexp.contact.rft_loop import set_kernel_threads
from lunarexp.signals import during


def foot_mesh_from_config(contact_cfg, foot_radius_m: float):
    """The configured foot mesh (validated) or the built-in hemisphere."""
    if contact_cfg.foot_mesh:
        return load_foot_mesh(contact_cfg.foot_mesh)
    return hemisphere_foot(foot_radius_m, faces=int(contact_cfg.foot_faces))


def rft_params(contact_cfg) -> RFTParams:
    """The kernel's :class:`RFTParams` from a ``contact`` config node (soil depth m, force cap N,
    rest speed m/s, stick N/m and N s/m)."""
    return RFTParams(
        soil_depth_m=float(contact_cfg.soil_depth_m),
        max_force_n=float(contact_cfg.max_force_n),
        v_static_m_s=float(contact_cfg.v_static_m_s),
        stick_stiffness_n_m=float(contact_cfg.stick_stiffness_n_m),
        stick_damping_n_s_m=float(contact_cfg.stick_damping_n_s_m),
    )


class RFTContact(ContactModel):
    """Granular soil by RFT: holds the mesh faces, the feet's rest state, the stress
    density per environment (``zeta``, redrawn on reset from ``contact.zeta_range``) and
    output buffers for N envs x 4 feet. The ground under the soil carries the friction
    (``contact.friction.soft_fallback``)."""

    kind = "rft"
    granular = True
    kernel = staticmethod(rft_foot_wrenches_packed)
    """The per-substep wrench function on packed faces (the granular model itself)."""
    kernel_compiler = staticmethod(compile_kernel)

    def __init__(self, contact_cfg, robot_cfg, num_envs: int, threads: int = 0, num_feet: int = 4):
        super().__init__(contact_cfg, robot_cfg, num_envs, threads)
        self.mesh = foot_mesh_from_config(contact_cfg, float(robot_cfg.foot_radius_m))
        self.faces = pack_faces(*mesh_faces(self.mesh))
        with during("the RFT kernel compile"):
            compile_rest(
                notify=lambda msg: print(f"[lunarexp] {msg}", file=sys.stderr, flush=True),
                kernel=self.kernel,
                kernel_compiler=self.kernel_compiler,
            )
        self.params = rft_params(contact_cfg)
        self.soil_depth_m = float(contact_cfg.soil_depth_m)
        b = num_envs * num_feet
        self.shape = (num_envs, num_feet)
        # Force and torque side by side, as MuJoCo's xfrc_applied rows want them.
        self.wrench = np.zeros((num_envs, num_feet, 6))
        self.force_w = np.zeros((b, 3))  # contiguous kernel outputs: one compiled variant
        self.torque_w = np.zeros((b, 3))
        self.depth_m = np.zeros(b)
        self.zeta_feet = np.zeros(b)
        self._soil_point = np.zeros((num_envs, num_feet, 3))
        self.rest = RestState(b, self.kernel)
        self.zeta = np.full(num_envs, float(contact_cfg.zeta))
        """(N,) stress density of each environment's soil, N/m^3."""

    @property
    def soil_offset_m(self) -> float:
        return self.soil_depth_m

    @property
    def foot_visual_mesh(self):
        return self.mesh.vertices, self.mesh.faces

    def initial_friction(self, rng: np.random.Generator) -> np.ndarray:
        return np.full(self.num_envs, float(self.cfg.friction.soft_fallback))

    def friction_geoms(self, info):
        return info.ground_geoms, info.foot_geoms

    def reset(self, env_ids, rng: np.random.Generator | None = None) -> None:
        """Forget the stick anchors of these environments' feet; with ``rng``, redraw their
        zeta log-uniformly from ``contact.zeta_range`` (when set)."""
        self.rest.anchored.reshape(self.shape)[env_ids] = False
        if rng is not None and self.cfg.zeta_range is not None:
            lo, hi = (float(v) for v in self.cfg.zeta_range)
            self.zeta[env_ids] = np.exp(rng.uniform(math.log(lo), math.log(hi), len(env_ids)))

    def step(self, view, substeps: int, measure: bool) -> ContactStep:
        """Each substep: the wrench on every foot from the current state, then one substep
        (so this model always steps one substep at a time)."""
        n = self.num_envs
        fz_sum = np.zeros((n, 4))
        sink_max = np.zeros((n, 4))
        bottomed = np.zeros((n, 4), bool)
        for _ in range(substeps):
            pos, rot, linvel, angvel = view.foot_state()
            ground_z, ground_n = view.ground_under(pos)
            wrench, depth = self.wrenches(pos, rot, linvel, angvel, ground_z, ground_n, self.zeta)
            view.apply_foot_wrench(wrench)
            view.substep()
            touch = view.foot_touch_n()
            fz_sum += wrench[..., 2] + touch
            np.maximum(sink_max, depth, out=sink_max)
            # The foot went through the soil layer onto the rigid ground under it.
            bottomed |= touch > 0.0
        # Ground reaction per foot: mean over the control step of the RFT vertical force plus
        # the fallback ground's normal force (touch sensor) where the foot went through the soil.
        return ContactStep(fz_sum / substeps, sink_max, bottomed)

    def wrenches(
        self,
        foot_pos_w,
        foot_rotmat_w,
        foot_linvel_w,
        foot_angvel_w,
        ground_z_m,
        ground_normal_w,
        zeta_n_m3,
    ):
        """Arrays shaped (N, 4, ...) in; (wrench (N,4,6), sinkage (N,4)) out.

        ``ground_z_m`` (N, 4) and ``ground_normal_w`` (N, 4, 3): terrain under each foot.
        ``zeta_n_m3`` (N,): per-environment stress density. The wrench is force (N) then
        torque (N m) about the foot origin, world frame; both outputs are buffers this
        object reuses on the next call. Call once per physics substep: it advances the feet's
        stick anchors (``lunarexp.contact.rest``).
        """
        n, k = self.shape
        # numba's thread count is per calling thread, so it is set where the kernel runs.
        set_kernel_threads(self.threads)
        soil_point = self._soil_point
        soil_point[..., :2] = foot_pos_w[..., :2]
        soil_point[..., 2] = ground_z_m
        soil_point += self.soil_depth_m * ground_normal_w
        self.zeta_feet.reshape(n, k)[:] = zeta_n_m3[:, None]
        self.rest.wrenches(
            self.faces,
            foot_pos_w.reshape(-1, 3),
            foot_rotmat_w.reshape(-1, 3, 3),
            foot_linvel_w.reshape(-1, 3),
            foot_angvel_w.reshape(-1, 3),
            soil_point.reshape(-1, 3),
            ground_normal_w.reshape(-1, 3),
            self.zeta_feet,
            self.params,
            self.force_w,
            self.torque_w,
            self.depth_m,
        )
        self.wrench[..., :3] = self.force_w.reshape(n, k, 3)
        self.wrench[..., 3:] = self.torque_w.reshape(n, k, 3)
        return self.wrench, self.depth_m.reshape(n, k)


class RFT3DContact(RFTContact):
    """Granular soil by 3D-RFT (:mod:`lunarexp.contact.rft3d`): everything as
    :class:`RFTContact` (mesh, soil layer, rest state, force cap, fallback ground) but the
    per-face stress; ``zeta`` holds the medium's 3D-RFT scale xi_n, N/m^3."""

    kind = "rft3d"
    kernel = staticmethod(rft3d_foot_wrenches_packed)
    kernel_compiler = staticmethod(compile_kernel3d)
