"""Build the arachnid quadruped (and its ground) as a MuJoCo model with ``mujoco.MjSpec``.

Frames: world z up, gravity -z. Base frame x forward, z up. Legs are radially symmetric at
45 (fl), 135 (rl), 225 (rr) and 315 (fr) degrees about the base z axis. Each leg: hip yaw
about base z; a yaw link out along the leg's radial direction; hip pitch and knee about
the leg's tangential axis, oriented so that positive angles lift the distal link; a
spherical foot at the end of the shank.

Masses (RobotConfig): the base is a uniform box; links are capsules of
``link_density_kg_m x length``; a DT50M motor (cylinder, no collision) sits on each joint
axis inside the body that joint moves, and its reflected rotor inertia
``rotor_inertia x gear_ratio^2`` is the joint's ``armature``. MuJoCo derives the bodies'
inertias from the geoms' masses and shapes.

Joints are driven by MuJoCo position actuators (kp, kv = kd, force limited to the torque
limit): the PD runs inside each physics substep, in C.

Collision: robot geoms have contype 1 / conaffinity 0 and the ground contype 0 /
conaffinity 1, so the robot collides with the ground only, never with itself (parent-child
filtering would not cover grandchildren). ``physics.collide = feet`` leaves the base box and
the thigh and shank capsules out of collision (contype 0), the feet alone meeting the ground.

Solver settings (``physics``: solver, iterations, line-search iterations, friction cone) are
written to the model's options; None keeps MuJoCo's defaults, which are the report's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from lunarexp.config import option_value

LEGS: tuple[str, ...] = ("fl", "rl", "rr", "fr")
"""Leg order everywhere (joints, actuators, feet): counter-clockwise from front-left."""
LEG_ANGLES_RAD: dict[str, float] = {
    "fl": math.pi / 4,
    "rl": 3 * math.pi / 4,
    "rr": 5 * math.pi / 4,
    "fr": 7 * math.pi / 4,
}
JOINT_KINDS: tuple[str, ...] = ("yaw", "pitch", "knee")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{kind}" for leg in LEGS for kind in JOINT_KINDS)
FOOT_NAMES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEGS)

#: Bodies whose contact with the ground is undesired (counted and terminating).
UNDESIRED_CONTACT_BODIES: tuple[str, ...] = ("base",) + tuple(
    f"{leg}_{part}" for leg in LEGS for part in ("thigh", "shank")
)

VIEW_EXTENT_M: float = 2.0
"""The model's ``stat.extent``: the size of the scene a camera frames (the robot and a
stride around it), not of the ground. MuJoCo scales the clip planes by it (near
``vis.map.znear x extent`` = 2 cm, far ``vis.map.zfar x extent`` = 100 m); computed from
a Perlin field's 50 m edge ring it was 208 m, which put the near plane 2.1 m from every
camera and clipped the robot's base and the nearer half of the ground (issue 37)."""

_ROBOT = dict(contype=1, conaffinity=0)
_NO_COLLISION = dict(contype=0, conaffinity=0)


@dataclass(frozen=True)
class RobotInfo:
    """Indices into the compiled model that the environment needs."""

    base_body: int
    foot_bodies: np.ndarray  # (4,) body ids
    foot_sites: np.ndarray  # (4,) site ids (foot centres)
    foot_geoms: np.ndarray  # (4,) collision sphere geom ids
    ground_geom: int  # the terrain geom (heightfield or plane)
    ground_geoms: np.ndarray  # every ground geom: the terrain and its edge ring
    qpos_joints: np.ndarray  # (12,) qpos addresses of the leg joints
    qvel_joints: np.ndarray  # (12,) qvel addresses
    sensor_foot_linvel: np.ndarray  # (4, 3) sensordata indices (world frame)
    sensor_foot_angvel: np.ndarray  # (4, 3)
    sensor_foot_touch: np.ndarray  # (4,)
    sensor_undesired_touch: np.ndarray  # (len(UNDESIRED_CONTACT_BODIES),) MuJoCo touch
    # The collision geom of each UNDESIRED_CONTACT_BODIES body (base box, thigh and shank
    # capsules): what the environment tests against the surface for undesired contact.
    undesired_geoms: np.ndarray
    default_q: np.ndarray  # (12,)
    q_min: np.ndarray  # (12,)
    q_max: np.ndarray  # (12,)
    total_mass_kg: float
    stand_height_m: float  # base centre above the foot bottoms in the default pose


def leg_foot_offset(robot_cfg, q: tuple[float, float, float]) -> np.ndarray:
    """Foot centre relative to the hip-yaw axis, in the leg's frame (radial, tangential, z),
    for joint angles q = (yaw, pitch, knee); yaw rotates the result about z."""
    yaw, pitch, knee = q
    radial = (
        robot_cfg.yaw_link_m
        + robot_cfg.thigh_m * math.cos(pitch)
        + robot_cfg.shank_m * math.cos(pitch + knee)
    )
    z = robot_cfg.thigh_m * math.sin(pitch) + robot_cfg.shank_m * math.sin(pitch + knee)
    return np.array([radial * math.cos(yaw), radial * math.sin(yaw), z])


def stand_height_m(robot_cfg) -> float:
    """Height of the base centre above the ground when the feet touch it in the default pose."""
    foot = leg_foot_offset(robot_cfg, tuple(robot_cfg.default_q))
    return float(-foot[2] + robot_cfg.foot_radius_m)


def _axis_angle_quat(axis: np.ndarray, angle: float) -> list[float]:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    s = math.sin(angle / 2)
    return [math.cos(angle / 2), *(axis * s)]


def _foot_site_quat(leg_angle_rad: float, pitch_plus_knee_rad: float) -> list[float]:
    """Quaternion (w, x, y, z) of a frame inside the foot body that is world-aligned when
    the leg (at yaw 0) has pitch + knee = ``pitch_plus_knee_rad``: the inverse of the foot
    body's rotation Rz(leg angle) R_{-y}(pitch + knee)."""
    body = np.zeros(4)
    mujoco.mju_mulQuat(
        body,
        np.array(_axis_angle_quat([0, 0, 1], leg_angle_rad)),
        np.array(_axis_angle_quat([0, -1, 0], pitch_plus_knee_rad)),
    )
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, body)
    return inv.tolist()


def _add_capsule_link(body, name, length_m, robot_cfg, collision: dict):
    """Capsule along the body's local +x from 0 to length_m, with collision flags
    ``collision`` (contype, conaffinity)."""
    geom = body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, length_m, 0, 0],
        size=[robot_cfg.link_radius_m, 0, 0],
        mass=robot_cfg.link_density_kg_m * length_m,
        rgba=[0.75, 0.75, 0.78, 1],
        **collision,
    )
    return geom


def _add_motor(body, name, robot_cfg, axis_local):
    """DT50M as a solid cylinder on the joint axis; mass only, no collision."""
    axis = np.asarray(axis_local, float)
    half = robot_cfg.motor_radius_m * 0.6
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[*(-axis * half), *(axis * half)],
        size=[robot_cfg.motor_radius_m, 0, 0],
        mass=robot_cfg.motor_mass_kg,
        rgba=[0.2, 0.2, 0.25, 1],
        group=1,
        **_NO_COLLISION,
    )


def _set_solver_options(option, physics) -> None:
    """Write ``physics`` (PhysicsConfig) solver settings to an MjSpec's option."""
    option.solver = getattr(mujoco.mjtSolver, f"mjSOL_{option_value(physics.solver).upper()}")
    option.iterations = int(physics.iterations)
    option.ls_iterations = int(physics.ls_iterations)
    option.cone = getattr(mujoco.mjtCone, f"mjCONE_{option_value(physics.cone).upper()}")


def build_spec(
    robot_cfg,
    physics_hz: float,
    gravity_m_s2: float,
    add_ground=None,
    foot_visual_mesh=None,
    physics=None,
) -> mujoco.MjSpec:
    """MjSpec of the ground and the robot.

    ``add_ground(spec) -> geom``: adds the ground geom named "terrain" (e.g.
    ``lambda spec: terrain.add_to_spec(spec, difficulty)``), and possibly more ground geoms
    (a heightfield's edge ring); None = a flat plane at z = 0. Every geom of the worldbody is
    ground and gets the ground's collision flags.

    ``foot_visual_mesh``: optional (vertices (V,3), faces (F,3)) of the RFT foot, added as a
    visual-only mesh on each foot body (the collision sphere stays: it meets the rigid
    fallback ground under the soil).

    ``physics``: PhysicsConfig (solver settings, collision set); None = MuJoCo's defaults
    and every collision geom.
    """
    rc = robot_cfg
    body_collision = _ROBOT
    if physics is not None and option_value(physics.collide) == "feet":
        body_collision = _NO_COLLISION
    spec = mujoco.MjSpec()
    spec.modelname = "lunarexp_quadruped"
    spec.compiler.degree = False  # radians everywhere (MjSpec defaults to degrees)
    spec.option.timestep = 1.0 / float(physics_hz)
    spec.option.gravity = [0.0, 0.0, -float(gravity_m_s2)]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if physics is not None:
        _set_solver_options(spec.option, physics)
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    spec.stat.extent = VIEW_EXTENT_M

    world = spec.worldbody
    if add_ground is not None:
        add_ground(spec)
    else:
        world.add_geom(
            name="terrain",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[50, 50, 0.1],
            rgba=[0.55, 0.52, 0.48, 1],
        )
    for geom in world.geoms:
        geom.contype = 0
        geom.conaffinity = 1
        geom.condim = 3
    world.add_light(pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)

    base = world.add_body(name="base", pos=[0, 0, stand_height_m(rc)])
    base.add_freejoint(name="root")
    hx, hy, hz = (0.5 * s for s in rc.base_size_m)
    base.add_geom(
        name="base",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, hz],
        mass=rc.base_mass_kg,
        rgba=[0.85, 0.55, 0.2, 1],
        **body_collision,
    )
    base.add_site(
        name="base_touch",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx + 0.005, hy + 0.005, hz + 0.005],
        rgba=[0, 0, 0, 0],
    )
    base.add_site(name="imu", pos=[0, 0, 0])
    base.add_camera(
        name="track",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0, -1.6, 0.9],
        xyaxes=[1, 0, 0, 0, 0.5, 1],
    )

    for leg in LEGS:
        _add_leg(spec, base, leg, rc, body_collision, foot_visual_mesh)
    _add_sensors(spec)
    return spec


def _add_leg(spec, base, leg: str, rc, body_collision: dict, foot_visual_mesh) -> None:
    """One leg on ``base``: hip yaw, thigh (pitch) and shank (knee) bodies with their joints,
    motors, links, collision geoms and touch sites, the foot sphere (and the RFT foot's
    visual mesh), and the leg's three position actuators."""
    armature = rc.rotor_inertia_kg_m2 * rc.gear_ratio**2
    tangential_axis = [0, -1, 0]  # positive rotation lifts the link (+x towards +z)

    phi = LEG_ANGLES_RAD[leg]
    hip_pos = [rc.hip_radius_m * math.cos(phi), rc.hip_radius_m * math.sin(phi), 0.0]
    yaw_body = base.add_body(name=f"{leg}_hip", pos=hip_pos, quat=_axis_angle_quat([0, 0, 1], phi))
    yaw_body.add_joint(
        name=f"{leg}_yaw",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 0, 1],
        range=[rc.q_min[0], rc.q_max[0]],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=armature,
        damping=rc.joint_damping_nm_s_rad,
    )
    _add_motor(yaw_body, f"{leg}_yaw_motor", rc, [0, 0, 1])
    _add_capsule_link(yaw_body, f"{leg}_yaw_link", rc.yaw_link_m, rc, _NO_COLLISION)

    thigh = yaw_body.add_body(name=f"{leg}_thigh", pos=[rc.yaw_link_m, 0, 0])
    thigh.add_joint(
        name=f"{leg}_pitch",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=tangential_axis,
        range=[rc.q_min[1], rc.q_max[1]],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=armature,
        damping=rc.joint_damping_nm_s_rad,
    )
    _add_motor(thigh, f"{leg}_pitch_motor", rc, [0, 1, 0])
    _add_capsule_link(thigh, f"{leg}_thigh", rc.thigh_m, rc, body_collision)
    thigh.add_site(
        name=f"{leg}_thigh_touch",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, rc.thigh_m, 0, 0],
        size=[rc.link_radius_m + 0.004, 0, 0],
        rgba=[0, 0, 0, 0],
    )

    shank = thigh.add_body(name=f"{leg}_shank", pos=[rc.thigh_m, 0, 0])
    shank.add_joint(
        name=f"{leg}_knee",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=tangential_axis,
        range=[rc.q_min[2], rc.q_max[2]],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=armature,
        damping=rc.joint_damping_nm_s_rad,
    )
    _add_motor(shank, f"{leg}_knee_motor", rc, [0, 1, 0])
    # The shank's collision capsule stops short of the foot so foot contacts stay foot contacts.
    shank_collide_m = max(rc.shank_m - 2.5 * rc.foot_radius_m, 0.01)
    _add_capsule_link(shank, f"{leg}_shank", rc.shank_m, rc, _NO_COLLISION)
    shank.add_geom(
        name=f"{leg}_shank_collision",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, shank_collide_m, 0, 0],
        size=[rc.link_radius_m, 0, 0],
        mass=0.0,
        rgba=[0, 0, 0, 0],
        group=3,
        **body_collision,
    )
    shank.add_site(
        name=f"{leg}_shank_touch",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, shank_collide_m, 0, 0],
        size=[rc.link_radius_m + 0.004, 0, 0],
        rgba=[0, 0, 0, 0],
    )

    foot = shank.add_body(name=f"{leg}_foot", pos=[rc.shank_m, 0, 0])
    foot.add_geom(
        name=f"{leg}_foot",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[rc.foot_radius_m, 0, 0],
        mass=rc.foot_mass_kg,
        rgba=[0.3, 0.3, 0.35, 1],
        condim=3,
        **_ROBOT,
    )
    # The foot site's frame is world-aligned in the default pose (z up), so a foot mesh
    # given "flat side up, z up" (the RFT hemisphere) has its dome down when standing.
    foot_quat = _foot_site_quat(phi, rc.default_q[1] + rc.default_q[2])
    foot.add_site(name=f"{leg}_foot", pos=[0, 0, 0], quat=foot_quat)
    foot.add_site(
        name=f"{leg}_foot_touch",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[rc.foot_radius_m + 0.005, 0, 0],
        rgba=[0, 0, 0, 0],
    )
    if foot_visual_mesh is not None:
        verts, faces = foot_visual_mesh
        spec.add_mesh(
            name=f"{leg}_foot_mesh",
            uservert=np.asarray(verts, float).ravel().tolist(),
            userface=np.asarray(faces, int).ravel().tolist(),
        )
        foot.add_geom(
            name=f"{leg}_foot_visual",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{leg}_foot_mesh",
            mass=0.0,
            group=2,
            quat=foot_quat,
            rgba=[0.3, 0.3, 0.35, 1],
            **_NO_COLLISION,
        )

    for kind in JOINT_KINDS:
        act = spec.add_actuator(
            name=f"{leg}_{kind}", target=f"{leg}_{kind}", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.set_to_position(kp=rc.kp_nm_rad, kv=rc.kd_nm_s_rad)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-rc.torque_limit_nm, rc.torque_limit_nm]


def _add_sensors(spec) -> None:
    """Foot velocity and touch sensors, and the touch sites of the base, thighs and shanks."""
    for leg in LEGS:
        spec.add_sensor(
            name=f"{leg}_foot_linvel",
            type=mujoco.mjtSensor.mjSENS_FRAMELINVEL,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{leg}_foot",
        )
        spec.add_sensor(
            name=f"{leg}_foot_angvel",
            type=mujoco.mjtSensor.mjSENS_FRAMEANGVEL,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{leg}_foot",
        )
        spec.add_sensor(
            name=f"{leg}_foot_touch",
            type=mujoco.mjtSensor.mjSENS_TOUCH,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{leg}_foot_touch",
        )
    for body in UNDESIRED_CONTACT_BODIES:
        spec.add_sensor(
            name=f"{body}_touch",
            type=mujoco.mjtSensor.mjSENS_TOUCH,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{body}_touch",
        )


def _collision_geom(body: str) -> str:
    """Name of the collision geom of an UNDESIRED_CONTACT_BODIES body (the shank's visual
    capsule reaches the foot; its collision capsule stops short of it)."""
    return f"{body}_collision" if body.endswith("_shank") else body


def robot_info(model: mujoco.MjModel, robot_cfg) -> RobotInfo:
    """Look up the ids the environment needs in a compiled model."""

    def sensor_slice(name: str) -> np.ndarray:
        sid = model.sensor(name).id
        adr, dim = model.sensor_adr[sid], model.sensor_dim[sid]
        return np.arange(adr, adr + dim)

    joints = [model.joint(n) for n in JOINT_NAMES]
    base = model.body("base").id
    total_mass = float(model.body_subtreemass[base])
    return RobotInfo(
        base_body=base,
        foot_bodies=np.array([model.body(n).id for n in FOOT_NAMES]),
        foot_sites=np.array([model.site(n).id for n in FOOT_NAMES]),
        foot_geoms=np.array([model.geom(n).id for n in FOOT_NAMES]),
        ground_geom=model.geom("terrain").id,
        ground_geoms=np.flatnonzero(model.geom_bodyid == 0),
        qpos_joints=np.array([model.jnt_qposadr[j.id] for j in joints]),
        qvel_joints=np.array([model.jnt_dofadr[j.id] for j in joints]),
        sensor_foot_linvel=np.stack([sensor_slice(f"{leg}_foot_linvel") for leg in LEGS]),
        sensor_foot_angvel=np.stack([sensor_slice(f"{leg}_foot_angvel") for leg in LEGS]),
        sensor_foot_touch=np.array([sensor_slice(f"{leg}_foot_touch")[0] for leg in LEGS]),
        sensor_undesired_touch=np.array(
            [sensor_slice(f"{b}_touch")[0] for b in UNDESIRED_CONTACT_BODIES]
        ),
        undesired_geoms=np.array(
            [model.geom(_collision_geom(b)).id for b in UNDESIRED_CONTACT_BODIES]
        ),
        default_q=np.tile(np.asarray(robot_cfg.default_q, float), len(LEGS)),
        q_min=np.tile(np.asarray(robot_cfg.q_min, float), len(LEGS)),
        q_max=np.tile(np.asarray(robot_cfg.q_max, float), len(LEGS)),
        total_mass_kg=total_mass,
        stand_height_m=stand_height_m(robot_cfg),
    )


def build_model(
    robot_cfg,
    physics_hz: float,
    gravity_m_s2: float,
    add_ground=None,
    foot_visual_mesh=None,
    physics=None,
) -> tuple[mujoco.MjModel, RobotInfo]:
    """Compile the model. Keyframe 0 ("default") is the default pose standing on z = 0.

    qpos0 stays the all-zero pose: MuJoCo measures hinge angles from qpos0, so moving it
    would shift the joint angle origin.
    """
    spec = build_spec(robot_cfg, physics_hz, gravity_m_s2, add_ground, foot_visual_mesh, physics)
    model = spec.compile()
    info = robot_info(model, robot_cfg)
    qpos = model.qpos0.copy()
    qpos[2] = info.stand_height_m
    qpos[info.qpos_joints] = info.default_q
    spec.add_key(name="default", qpos=qpos.tolist(), ctrl=info.default_q.tolist())
    model = spec.compile()
    return model, info
