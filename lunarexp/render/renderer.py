"""Offscreen frames of the quadruped with ``mujoco.Renderer``: GL backend, scene decoration.

Backend: MuJoCo binds its GL context class (``MUJOCO_GL``) and PyOpenGL its platform
(``PYOPENGL_PLATFORM``) when they are first imported, so :func:`select_gl_backend` runs
before either: a user-set ``MUJOCO_GL`` is honoured, else OSMesa (software, needs
libOSMesa; works on any headless host), else EGL. When mujoco was imported earlier in the
process (a test session, the report CLI), the chosen backend's context class is bound into
MuJoCo's renderer module instead, which reads it when each Renderer is created.

Scene (world frame, z up): the model's ``track`` camera (fixed orientation, follows the
robot's centre of mass); for soft contact, the terrain drawn at the soil surface
``soil_offset_m`` above the rigid fallback ground, in the regolith colour; feet coloured by
contact state (green: stance, red: swing).
"""

from __future__ import annotations

import ctypes
import os
import sys
from dataclasses import dataclass

import numpy as np

OFFSCREEN_BACKENDS = ("osmesa", "egl")
"""Tried in this order when MUJOCO_GL is not set."""
_LIBRARIES = {"osmesa": ("libOSMesa.so.8", "libOSMesa.so"), "egl": ("libEGL.so.1", "libEGL.so")}

FOOT_STANCE_RGBA = (0.15, 0.75, 0.25, 1.0)
"""Foot in contact (vertical ground force above contact.contact_force_threshold_n)."""
FOOT_SWING_RGBA = (0.85, 0.15, 0.15, 1.0)
SOIL_RGBA = (0.80, 0.72, 0.55, 1.0)
"""Regolith surface, opaque: a translucent one halves the frame rate under software GL
(measured on OSMesa, 320 x 240: 12 fps against 20), and a sunk foot hides as in real soil."""


class RenderUnavailable(RuntimeError):
    """No GL backend can render offscreen in this process."""


def _library_loads(backend: str) -> bool:
    for name in _LIBRARIES[backend]:
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


def select_gl_backend() -> str:
    """Set MUJOCO_GL (and PYOPENGL_PLATFORM) for offscreen rendering; returns the backend.

    Call before mujoco is imported where possible. Raises RenderUnavailable when neither
    OSMesa nor EGL is installed and the user did not choose a backend.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not chosen:
        for backend in OFFSCREEN_BACKENDS:
            if _library_loads(backend):
                chosen = backend
                break
        else:
            raise RenderUnavailable(
                "no offscreen GL backend: neither libOSMesa (apt install libosmesa6) nor "
                "libEGL loads; or set MUJOCO_GL yourself"
            )
        os.environ["MUJOCO_GL"] = chosen
    if chosen in OFFSCREEN_BACKENDS and "OpenGL" not in sys.modules:
        os.environ.setdefault("PYOPENGL_PLATFORM", chosen)
    if "mujoco" in sys.modules:
        _bind_context_class(chosen)
    return chosen


def _bind_context_class(backend: str) -> None:
    """Point MuJoCo's renderer at ``backend``'s GL context when mujoco was imported first."""
    if backend not in OFFSCREEN_BACKENDS:
        return
    # mujoco's modules are imported in this file's functions, after select_gl_backend: the
    # GL platform is fixed when they first load (module docstring).
    from mujoco.rendering.classic import gl_context

    current = getattr(getattr(gl_context, "GLContext", None), "__module__", "")
    if current == f"mujoco.{backend}":
        return
    try:
        if backend == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.egl import GLContext
    except ImportError as exc:
        raise RenderUnavailable(
            f"MUJOCO_GL={backend} cannot load in this process (OpenGL was imported earlier "
            f"with another platform?): {exc}"
        ) from exc
    gl_context.GLContext = GLContext


def check_rendering() -> str:
    """Create and close a tiny renderer; returns the backend or raises RenderUnavailable."""
    backend = select_gl_backend()
    import mujoco  # after select_gl_backend (module docstring)

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>"
    )
    try:
        renderer = mujoco.Renderer(model, 16, 16)
    except Exception as exc:  # the backends raise ImportError, RuntimeError or GL errors
        raise RenderUnavailable(f"MUJOCO_GL={backend}: {type(exc).__name__}: {exc}") from exc
    renderer.close()
    return backend


@dataclass(frozen=True)
class SceneIds:
    """Geoms the decoration needs: the ground (terrain and its edge ring), and per foot every
    geom drawn for it."""

    ground_geoms: tuple[int, ...]
    foot_geoms: tuple[tuple[int, ...], ...]  # 4 feet x (collision sphere[, RFT mesh])


def scene_ids(model) -> SceneIds:
    """Look up the terrain and foot geoms of a lunarexp model by name."""
    import mujoco  # not at the top (module docstring); the robot model imports it too

    from lunarexp.robot.model import FOOT_NAMES

    feet = []
    for name in FOOT_NAMES:
        ids = [model.geom(name).id]
        visual = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{name}_visual")
        if visual >= 0:
            ids.append(visual)
        feet.append(tuple(ids))
    ground = tuple(int(g) for g in np.flatnonzero(model.geom_bodyid == 0))
    return SceneIds(ground_geoms=ground, foot_geoms=tuple(feet))


class FrameRenderer:
    """Renders (height, width, 3) uint8 frames of one robot state at a time.

    Use as a context manager (or call :meth:`close`): a Renderer left to the garbage
    collector frees its GL context during interpreter shutdown, which raises there.
    """

    def __init__(
        self,
        model,
        width: int = 320,
        height: int = 240,
        *,
        camera: str = "track",
        soil_offset_m: float | None = None,
    ):
        select_gl_backend()
        import mujoco  # after select_gl_backend (module docstring)

        self._mj = mujoco
        self.model = model
        # The offscreen buffer must hold the frame; the model's default is 640 x 480.
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), int(width))
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), int(height))
        self.data = mujoco.MjData(model)
        self.camera = camera
        self.soil_offset_m = soil_offset_m
        self.ids = scene_ids(model)
        try:
            self.renderer = mujoco.Renderer(model, int(height), int(width))
        except Exception as exc:
            raise RenderUnavailable(
                f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}: {type(exc).__name__}: {exc}"
            ) from exc
        # Shadow maps cost 4x the frame under software GL (measured on OSMesa, 320 x 240,
        # Perlin terrain: 6 fps with, 24 fps without); the feet's colours show contact.
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None

    def render(self, qpos: np.ndarray, foot_contact: np.ndarray | None = None) -> np.ndarray:
        """Frame of the robot at ``qpos``; ``foot_contact`` (4,) bool colours the feet."""
        self._update_scene(qpos, foot_contact)
        return self.renderer.render()

    def geom_ids(self, qpos: np.ndarray) -> np.ndarray:
        """(height, width) int: the id of the geom seen at each pixel of the frame at
        ``qpos``, -1 where none is (the background): what a frame shows, by geom."""
        self._update_scene(qpos, None)
        self.renderer.enable_segmentation_rendering()
        try:
            seg = self.renderer.render()
        finally:
            self.renderer.disable_segmentation_rendering()
        is_geom = seg[..., 1] == self._mj.mjtObj.mjOBJ_GEOM
        return np.where(is_geom, seg[..., 0], -1)

    def _update_scene(self, qpos: np.ndarray, foot_contact: np.ndarray | None) -> None:
        mj = self._mj
        self.data.qpos[:] = qpos
        # Positions only: bodies, geoms, the centre of mass the camera tracks, cameras.
        mj.mj_kinematics(self.model, self.data)
        mj.mj_comPos(self.model, self.data)
        mj.mj_camlight(self.model, self.data)
        self.renderer.update_scene(self.data, camera=self.camera)
        scene = self.renderer.scene
        if foot_contact is not None:
            self._colour_feet(scene, np.asarray(foot_contact, bool))
        if self.soil_offset_m is not None:
            self._add_soil(scene)

    def _colour_feet(self, scene, contact: np.ndarray) -> None:
        colour = {}
        for foot, ids in enumerate(self.ids.foot_geoms):
            for gid in ids:
                colour[gid] = FOOT_STANCE_RGBA if contact[foot] else FOOT_SWING_RGBA
        geom_obj = self._mj.mjtObj.mjOBJ_GEOM
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if g.objtype == geom_obj and g.objid in colour:
                g.rgba[:] = colour[g.objid]

    def _add_soil(self, scene) -> None:
        """Draw the ground geoms at the soil surface (the rigid fallback ground lies
        ``soil_offset_m`` below it) in the regolith colour."""
        geom_obj = self._mj.mjtObj.mjOBJ_GEOM
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if g.objtype == geom_obj and g.objid in self.ids.ground_geoms:
                g.pos[2] += self.soil_offset_m
                g.rgba[:] = SOIL_RGBA
