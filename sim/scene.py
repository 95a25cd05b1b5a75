"""Assemble the whole world: ``build_scene(SceneConfig()) -> mujoco.MjModel``."""

from __future__ import annotations

import mujoco
from pydantic import BaseModel, ConfigDict, Field

from sim import layout as L
from sim.distractors import add_distractor_cans
from sim.icub import DEFAULT_ROBOT, load_icub_spec
from sim.people import add_forearm_grips
from sim.robot import (
    HAND_BODIES,
    BaseMode,
    add_base,
    add_eyes,
    add_grasp_welds,
    add_hands,
    add_servos,
    assign_collision_classes,
)
from sim.world import add_world

SOLE_BELOW_ROOT_M = 0.6299
"""Height of ``root_link`` above the soles with the legs straight [m] (URDF geometry)."""
PLANAR_HOVER_M = 0.01
"""On the planar base the feet hover this far above the floor [m] (no foot contacts)."""


class SceneConfig(BaseModel):
    """What varies between scenes; everything else is fixed by :mod:`sim.layout`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    base_mode: BaseMode = "free"
    robot: str = DEFAULT_ROBOT
    robot_x: float = L.ROBOT_START.x
    robot_y: float = L.ROBOT_START.y
    robot_yaw: float = L.ROBOT_START.yaw
    user_x: float = L.USER_SEAT.x
    user_y: float = L.USER_SEAT.y
    user_yaw: float = L.USER_SEAT.yaw
    """Where the seated user's chair stands and which way the user faces [m, rad] (seeded per run
    by the drink and raise-arm experiments)."""
    timestep_s: float = Field(default=0.0025, ge=0.001, le=0.005, description="physics step [s]")
    camera_fovy_deg: float = Field(default=45.0, gt=10, lt=120)
    texture_seed: int = 0
    offscreen_width: int = 1280
    offscreen_height: int = 960
    distractor_cans: bool = Field(
        default=False, description="add two cans of the can's size with other artwork (sim.distractors)"
    )

    def robot_stance(self) -> L.Stance:
        return L.Stance(self.robot_x, self.robot_y, self.robot_yaw)

    @classmethod
    def at(cls, stance: L.Stance, **kwargs: object) -> SceneConfig:
        """A config with the robot placed at ``stance``."""
        return cls(robot_x=stance.x, robot_y=stance.y, robot_yaw=stance.yaw, **kwargs)  # type: ignore[arg-type]


def build_spec(cfg: SceneConfig) -> mujoco.MjSpec:
    """The editable spec of the scene (see :func:`build_scene`)."""
    spec = load_icub_spec(cfg.robot)
    spec.modelname = "surrogate"
    spec.compiler.fusestatic = True  # the URDF's ~180 empty sensor/skin frames cost speed
    spec.option.timestep = cfg.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.visual.global_.offwidth = cfg.offscreen_width
    spec.visual.global_.offheight = cfg.offscreen_height
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0  # multisampling costs a lot in software rendering
    height = SOLE_BELOW_ROOT_M + (PLANAR_HOVER_M if cfg.base_mode == "planar" else 0.0005)
    add_base(spec, cfg.base_mode, (cfg.robot_x, cfg.robot_y), cfg.robot_yaw, height)
    add_eyes(spec, cfg.camera_fovy_deg)
    add_hands(spec)
    add_servos(spec)
    add_world(spec, cfg.texture_seed, L.Stance(cfg.user_x, cfg.user_y, cfg.user_yaw))
    if cfg.distractor_cans:
        add_distractor_cans(spec, cfg.texture_seed)
    add_grasp_welds(spec)
    add_forearm_grips(spec, HAND_BODIES)
    assign_collision_classes(spec, cfg.base_mode)
    return spec


def build_scene(cfg: SceneConfig | None = None) -> mujoco.MjModel:
    """Compile the scene: the iCub (with what :mod:`sim.robot` adds) in the room of :mod:`sim.world`."""
    return build_spec(cfg or SceneConfig()).compile()
