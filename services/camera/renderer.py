"""Render the head camera from a :class:`schemas.robot.SimState`: the scene it names, its qpos.

Pure MuJoCo; knows nothing of the bus. Building the scene (loading the iCub's meshes) takes a
second or two, so the renderer keeps one scene and rebuilds only when a state names another.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from schemas.robot import SimState
from services.sim.camera import HeadCamera, Intrinsics
from sim.scene import SceneConfig, build_scene


class StateMismatch(ValueError):
    """A state that does not fit its scene (``nq`` differs from the model's)."""


@dataclass(frozen=True)
class Frame:
    """One rendered frame: RGB uint8 (H, W, 3) and metric z-depth float32 (H, W) [m]."""

    stamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray


class StateRenderer:
    """Keeps a model and a :class:`HeadCamera` of ``width`` x ``height`` for the current scene."""

    def __init__(self, width: int = 640, height: int = 480, scene: SceneConfig | None = None) -> None:
        self.width = width
        self.height = height
        self.scene: SceneConfig | None = None
        self._model: mujoco.MjModel | None = None
        self._data: mujoco.MjData | None = None
        self._camera: HeadCamera | None = None
        self.builds = 0
        if scene is not None:
            self._build(scene)

    @property
    def intrinsics(self) -> Intrinsics:
        assert self._camera is not None, "no scene yet"
        return self._camera.intrinsics

    def _build(self, scene: SceneConfig) -> None:
        self.close()
        self._model = build_scene(scene)
        self._data = mujoco.MjData(self._model)
        self._camera = HeadCamera(self._model, self.width, self.height)
        self.scene = scene
        self.builds += 1

    def render(self, state: SimState) -> Frame:
        """The head camera's view of ``state`` (rebuilding the scene if it names another)."""
        scene = SceneConfig(**state.scene)  # type: ignore[arg-type]
        if scene != self.scene:
            self._build(scene)
        assert self._model is not None and self._data is not None and self._camera is not None
        if state.nq != self._model.nq:
            raise StateMismatch(f"sim/state has nq {state.nq} but the scene it names has nq {self._model.nq}")
        self._data.qpos[:] = state.qpos
        mujoco.mj_kinematics(self._model, self._data)
        mujoco.mj_camlight(self._model, self._data)
        rgb, depth = self._camera.render(self._data)
        assert depth is not None
        return Frame(state.header.stamp_ns, rgb, depth)

    def close(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None
