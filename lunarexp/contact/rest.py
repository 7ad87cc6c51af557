"""The soil at rest: a stick-slip state per foot on top of rate-independent RFT.

RFT (:mod:`lunarexp.contact.rft`) gives the stress of grains that *yield*: a face moving in
any direction, at any speed, gets Li's stress for that direction. A foot at rest has no
direction of motion, hence no RFT force, although the grains under it can hold any load up
to the yield force. Granular media are rigid-plastic to a good approximation: below yield
they do not move, and unloading gives nothing back. This module adds that state.

**Stick anchor.** Each foot in the soil keeps an anchor point (world frame). While the
foot's origin moves slower than ``v_static_m_s`` the soil force on it is the trial force of
a stiff spring-damper towards the anchor, t = -k (p - p_anchor) - c v (N), as far as the
soil can bear it, like a Coulomb friction law whose limits are RFT's yield forces at the
foot's present depth. With s the soil normal, t splits into a normal part t_n = t . s and a
tangential part t_t = t - t_n s, each held up to the force RFT gives a motion that would
give way to it:

- normal: t_n > 0 (the soil bears the foot) up to R_n = F_in . s, F_in RFT's force on the
  foot translated into the soil along -s; t_n < 0 (the soil holds the foot down) up to
  R_n = -F_out . s, F_out that of a translation out of the soil along +s: for a dome whose
  flat top is above the surface no face leads then and R_n = 0;
- tangential: |t_t| up to R_t = -F_t . u_t, F_t RFT's force for a translation along
  u_t = -t_t / |t_t|, the drag (the kernel's pass with that probe velocity; the normal
  probes come from the same pass, see ``rft_foot_wrenches``).

Below its limit a part sticks (force = that part of t); beyond it, it slips at its limit
(t_t scaled to R_t, t_n clipped to R_n) and the anchor follows the foot. The force acts at
the foot origin, without torque: on a sphere about its origin (the hemisphere foot) the
grains' contact stresses pass through the centre, and RFT gives a sphere spinning about
its centre no stress either, so a stuck foot turns freely (a probe's torque, which does
not depend on the spin, could do work on a turning foot). For a mesh that is not a sphere
about its origin this leaves out the resting torque. Faster than
``v_static_m_s``, or on its first substep in the soil, a foot gets Li's RFT for its actual
motion (faces move at v + omega x r); its anchor is set where the spring-damper gives the
force just applied, so the force is continuous when a foot comes to rest. A foot whose
face centroids are all out of the soil has no force and no anchor. Hence:

- a resting foot carries a load inside RFT's yield forces at its depth without creeping:
  its weight up to the intrusion force, a sideways load up to the drag;
- a foot loaded beyond them sinks or slides with RFT's force for that direction, at any
  speed, so resting depths are RFT's plastic ones (a foot released at the surface sinks
  past the static depth, where the lift first equals its load, until the soil's work has
  absorbed the fall: the grains do not push it back);
- a foot lifted slowly loses its support within |t| / k of travel and then has RFT's
  extraction force, which pulls down or is zero: it is never pushed up.

**Energy.** The soil force is t scaled by a factor in [0, 1], so the only energy the soil
can give back is the spring's, |t|^2 / (2 k) <= R^2 / (2 k) per foot: 0.3 mJ for a foot
carrying a quarter of the robot's lunar weight (5.47 N) at the default k = 5e4 N/m, against
~1 J for the robot's 5 cm drop. A foot that stops after a plastic overshoot unloads from its
yield force R to its load W, giving back at most (R^2 - W^2) / (2 k).

**Stability of the explicit substep.** The spring-damper is integrated explicitly (the force
is computed from the state at the start of the substep). For a foot of effective mass m,
semi-implicit Euler stays stable while the spectral radius of its step map,
[[1 - k h^2 / m, h (1 - c h / m)], [-k h / m, 1 - c h / m]] (h the substep), stays below 1.
The default k = 5e4 N/m, c = 20 N s/m gives 0.76, 0.89 and 0.95 at 400, 800 and 1600 Hz for
the robot's lightest foot direction (m = 0.12 kg: foot, shank and the rotors' reflected
inertia; at 800 Hz and above it is stable down to the bare 0.046 kg foot), and a stuck foot
gives |t| / k = 0.11 mm under a quarter of the robot's weight.

Frames and units: world frame, z up; SI units (m, m/s, N, N m, N/m, N s/m).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from lunarexp.contact.rft_kernel import (
    FacePack,
    RFTParams,
    compile_kernel,
    pack_faces,
    rft_foot_wrenches_packed,
)


@njit(cache=False)
def _choose_probes(
    pos_w,
    linvel_w,
    angvel_w,
    soil_normal_w,
    anchor_w,
    anchored,
    v_static_m_s,
    stiffness_n_m,
    damping_n_s_m,
    probe_linvel_w,
    probe_angvel_w,
    trial_force_w,
    normal_sign,
    stuck,
):
    """Per foot: stuck or moving, and what RFT is evaluated with. Moving: the actual
    velocities, no normal probe. Stuck: the trial force t, the unit tangential probe u_t
    without spin and the normal probe's sign (+1 into the soil when t_n > 0)."""
    v2_static = v_static_m_s * v_static_m_s
    for b in range(pos_w.shape[0]):
        speed2 = linvel_w[b, 0] ** 2 + linvel_w[b, 1] ** 2 + linvel_w[b, 2] ** 2
        stuck[b] = anchored[b] and speed2 < v2_static
        if not stuck[b]:
            for i in range(3):
                probe_linvel_w[b, i] = linvel_w[b, i]
                probe_angvel_w[b, i] = angvel_w[b, i]
            normal_sign[b] = 0.0
            continue
        t_n = 0.0
        for i in range(3):
            t = -stiffness_n_m * (pos_w[b, i] - anchor_w[b, i]) - damping_n_s_m * linvel_w[b, i]
            trial_force_w[b, i] = t
            t_n += t * soil_normal_w[b, i]
        normal_sign[b] = 1.0 if t_n > 0.0 else (-1.0 if t_n < 0.0 else 0.0)
        tt = 0.0
        for i in range(3):
            tangential = trial_force_w[b, i] - t_n * soil_normal_w[b, i]
            probe_linvel_w[b, i] = -tangential
            probe_angvel_w[b, i] = 0.0
            tt += tangential * tangential
        inv_t = 1.0 / np.sqrt(tt) if tt > 0.0 else 0.0  # no tangential load: no probe
        for i in range(3):
            probe_linvel_w[b, i] *= inv_t


@njit(cache=False)
def _resolve(
    force_w,
    torque_w,
    normal_force_w,
    depth_m,
    pos_w,
    linvel_w,
    soil_normal_w,
    probe_linvel_w,
    trial_force_w,
    normal_sign,
    stuck,
    stiffness_n_m,
    damping_n_s_m,
    anchor_w,
    anchored,
):
    """Per foot, in place: a stuck foot's force (each part sticking or slipping, no torque)
    from the probe forces the kernel wrote; then the anchor that reproduces the applied
    force."""
    for b in range(pos_w.shape[0]):
        if depth_m[b] <= 0.0:
            anchored[b] = False  # out of the soil (the kernel's wrenches are zero)
            continue
        if stuck[b]:
            t_n = 0.0
            r_n = 0.0
            r_t = 0.0
            for i in range(3):
                t_n += trial_force_w[b, i] * soil_normal_w[b, i]
                r_n += normal_sign[b] * normal_force_w[b, i] * soil_normal_w[b, i]
                r_t -= force_w[b, i] * probe_linvel_w[b, i]
            r_n = max(r_n, 0.0)
            r_t = max(r_t, 0.0)
            carried_n = min(abs(t_n), r_n)
            tt = 0.0
            for i in range(3):
                tt += (trial_force_w[b, i] - t_n * soil_normal_w[b, i]) ** 2
            carried_t = min(np.sqrt(tt), r_t)
            t_scale = carried_t / np.sqrt(tt) if tt > 0.0 else 0.0
            for i in range(3):
                s_i = soil_normal_w[b, i]
                tangential = trial_force_w[b, i] - t_n * s_i
                force_w[b, i] = normal_sign[b] * carried_n * s_i + t_scale * tangential
                torque_w[b, i] = 0.0
        for i in range(3):
            anchor_w[b, i] = (
                pos_w[b, i] + (force_w[b, i] + damping_n_s_m * linvel_w[b, i]) / stiffness_n_m
            )
        anchored[b] = True


class RestState:
    """Stick anchors of B feet and the soil wrench that follows from them, substep by
    substep. Deterministic (serial, fixed order); the RFT kernel does the face sums.

    ``kernel``: the packed-faces wrench function whose yield forces cap the stick force
    (Li's RFT by default; ``rft3d_kernel.rft3d_foot_wrenches_packed`` for 3D-RFT): any
    function with the arguments and normal probe of
    :func:`lunarexp.contact.rft_kernel.rft_foot_wrenches_packed`."""

    def __init__(self, n_feet: int, kernel=rft_foot_wrenches_packed):
        self.kernel = kernel
        self.anchor_w = np.zeros((n_feet, 3))
        self.anchored = np.zeros(n_feet, dtype=np.bool_)
        self._stuck = np.zeros(n_feet, dtype=np.bool_)
        self._trial_w = np.zeros((n_feet, 3))
        self._probe_linvel_w = np.zeros((n_feet, 3))
        self._probe_angvel_w = np.zeros((n_feet, 3))
        self._normal_sign = np.zeros(n_feet)
        self._normal_force_w = np.zeros((n_feet, 3))

    def reset(self, feet) -> None:
        """Forget the anchors of ``feet`` (indices or a boolean mask): the next substep in the
        soil starts them from RFT."""
        self.anchored[feet] = False

    def wrenches(
        self,
        faces: FacePack,
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        zeta_n_m3,
        params: RFTParams,
        force_out,
        torque_out,
        depth_out,
    ):
        """Soil wrench on each foot this substep, and the anchors advanced to it.

        Arguments as :func:`lunarexp.contact.rft_kernel.rft_foot_wrenches_packed` for B feet;
        the outputs (float64, (B, 3), (B, 3), (B,)) are required and written in place.
        ``params.v_static_m_s = 0`` gives pure RFT (no foot is ever stuck).
        """
        k, c = float(params.stick_stiffness_n_m), float(params.stick_damping_n_s_m)
        pos_w, linvel_w, angvel_w, soil_normal_w = (
            np.ascontiguousarray(a, dtype=np.float64)
            for a in (pos_w, linvel_w, angvel_w, soil_normal_w)
        )
        _choose_probes(
            pos_w,
            linvel_w,
            angvel_w,
            soil_normal_w,
            self.anchor_w,
            self.anchored,
            float(params.v_static_m_s),
            k,
            c,
            self._probe_linvel_w,
            self._probe_angvel_w,
            self._trial_w,
            self._normal_sign,
            self._stuck,
        )
        self.kernel(
            faces,
            pos_w,
            rotmat_w,
            self._probe_linvel_w,
            self._probe_angvel_w,
            soil_point_w,
            soil_normal_w,
            zeta_n_m3,
            params,
            force_out,
            torque_out,
            depth_out,
            self._normal_sign,
            self._normal_force_w,
        )
        _resolve(
            force_out,
            torque_out,
            self._normal_force_w,
            depth_out,
            pos_w,
            linvel_w,
            soil_normal_w,
            self._probe_linvel_w,
            self._trial_w,
            self._normal_sign,
            self._stuck,
            k,
            c,
            self.anchor_w,
            self.anchored,
        )
        return force_out, torque_out, depth_out


def compile_rest(
    notify=None, kernel=rft_foot_wrenches_packed, kernel_compiler=compile_kernel
) -> bool:
    """Compile the RFT kernel and this module's per-foot passes now unless this process
    already has (none is cached on disk); ``notify(message)`` is called first when it has
    to. ``kernel`` as for :class:`RestState`, ``kernel_compiler`` its compile function
    (``compile_kernel(notify)``, returning whether it compiled). Returns whether it
    compiled."""
    if _choose_probes.signatures and _resolve.signatures:
        return kernel_compiler()
    if notify is not None:
        notify("compiling the RFT kernel and the rest state (once per process; ~10 s on 2 cores)")
    kernel_compiler()
    one, zero = np.ones((1, 3)), np.zeros((1, 3))
    RestState(1, kernel).wrenches(
        pack_faces(zero, [[0.0, 0.0, -1.0]], [1.0]),
        one,
        np.eye(3)[None],
        one,
        one,
        zero,
        one,
        np.ones(1),
        RFTParams(),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        np.zeros(1),
    )
    return True
