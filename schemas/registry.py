"""The one place that spells key expressions: every key, its message type, rate and publisher.

A key is ``<namespace>/<topic name>``; a topic name may hold one placeholder chunk such as
``{group}`` whose allowed values are listed (``None``: any single chunk of ``[a-z0-9_]``).
``docs/topics.md`` is generated from this table (``surrogate schemas export``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from enum import StrEnum

from schemas.base import Message
from schemas.bci import Attention, CalibrationCue, EegChunk, Intent, SsvepScores, StimulusSet
from schemas.foxglove import CameraCalibration, CompressedImage, FrameTransforms, PoseInFrame, PosesInFrame
from schemas.health import ServiceHealth
from schemas.lockstep import LockstepAck
from schemas.motion import DemonstrationTrial, GazeFixation, HumanPose
from schemas.planner import MotionGoal, MotionStatus, PlannerState
from schemas.robot import (
    HANDS,
    LIMB_GROUPS,
    BaseVelocity,
    Clock,
    GraspCommand,
    GraspState,
    JointCommand,
    JointState,
    Odometry,
    SimState,
    Wrench,
)
from schemas.vision import Detections, MemorisedObjects

DEFAULT_NAMESPACE = "surrogate"
HEALTH_PREFIX = "health"
"""Liveliness tokens live at ``<ns>/health/<service>`` (a separate key space from pub/sub)."""
LOCKSTEP_PREFIX = "lockstep"
"""Lockstep participants declare a liveliness token ``<ns>/lockstep/<participant>/<period_ns>``."""
CLOCK_TOPIC = "sim/clock"
"""The topic whose stamps *are* sim time (replay treats it apart: kept, or synthesised)."""
HEARTBEAT_TOPIC = "diag/{service}"
"""Every service's heartbeat (replay leaves recorded ones out by default)."""

TRUTH_ENTITIES: tuple[str, ...] = (
    "base",
    "hand_left",
    "hand_right",
    "camera",
    "can",
    "user_head",
    "mouth",
    "forearm",
    "marker",
)

_CHUNK = re.compile(r"^[a-z0-9_]+$")
_NAMESPACE = re.compile(r"^[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*$")


class QueuePolicy(StrEnum):
    """How a subscriber's bounded queue behaves when the consumer is slower than the sender."""

    LATEST = "latest"
    """Keep only the newest few samples: states and images, where old data is worthless."""
    LOSSLESS = "lossless"
    """Keep every sample in a deep queue; an overflow is counted and logged as an error."""


class KeyError_(LookupError):
    """A key expression that the registry does not know, or a placeholder value it refuses."""


@dataclass(frozen=True)
class Topic:
    """One row of the registry."""

    name: str
    """Key after the namespace, e.g. ``sim/joint_states`` or ``cmd/joints/{group}``."""
    model: type[Message]
    rate_hz: float | None
    """Nominal publishing rate; ``None`` for event-driven topics."""
    publisher: str
    """The service that publishes it (``*``: every service, each on its own instance or with its
    name in the message). For a topic with a placeholder, ``owners`` may name one per instance."""
    policy: QueuePolicy
    description: str
    choices: tuple[str, ...] | None = None
    """Allowed values of the placeholder chunk, if the name has one."""
    max_payload_bytes: int = 1 << 20
    evaluation_only: bool = False
    """Ground truth: for evaluation and tests only, never for control, planning or vision. A bus
    refuses to subscribe to it unless its role is ``evaluator`` or ``user_standin``."""
    owners: tuple[tuple[str, str], ...] = ()
    """``(placeholder value, service)`` pairs: the one service that publishes each instance."""
    _pattern: re.Pattern[str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pattern = "^" + re.sub(r"\\\{[a-z_]+\\\}", r"(?P<param>[a-z0-9_]+)", re.escape(self.name)) + "$"
        object.__setattr__(self, "_pattern", re.compile(pattern))

    @property
    def placeholder(self) -> str | None:
        match = re.search(r"\{([a-z_]+)\}", self.name)
        return match.group(1) if match else None

    def key(self, namespace: str = DEFAULT_NAMESPACE, param: str | None = None) -> str:
        """The concrete key expression, e.g. ``surrogate/cmd/joints/head``."""
        check_namespace(namespace)
        name = self.name
        if self.placeholder is not None:
            if param is None:
                raise KeyError_(f"topic {self.name!r} needs a value for {{{self.placeholder}}}")
            self._check_param(param)
            name = name.replace("{" + self.placeholder + "}", param)
        elif param is not None:
            raise KeyError_(f"topic {self.name!r} takes no parameter, got {param!r}")
        return f"{namespace}/{name}"

    @property
    def name_glob(self) -> str:
        """The name with its placeholder as ``*`` (``cmd/joints/*``), for globs over topic names."""
        if self.placeholder is None:
            return self.name
        return self.name.replace("{" + self.placeholder + "}", "*")

    def wildcard(self, namespace: str = DEFAULT_NAMESPACE) -> str:
        """Key expression matching every instance, e.g. ``surrogate/cmd/joints/*``."""
        check_namespace(namespace)
        return f"{namespace}/{self.name_glob}"

    def match(self, name: str) -> str | bool | None:
        """The placeholder value if ``name`` (without namespace) is an instance of this topic;
        ``True`` for a match without placeholder; ``False`` otherwise."""
        m = self._pattern.match(name)
        if m is None:
            return False
        if self.placeholder is None:
            return True
        value = m.group("param")
        if self.choices is not None and value not in self.choices:
            return False
        return str(value)

    def owner(self, param: str | None = None) -> str:
        """The service that publishes this topic (or its instance ``param``)."""
        for value, service in self.owners:
            if value == param:
                return service
        return self.publisher

    def _check_param(self, value: str) -> None:
        if self.choices is not None and value not in self.choices:
            raise KeyError_(
                f"{value!r} is not a valid {{{self.placeholder}}} for {self.name!r}; choose one of {list(self.choices)}"
            )
        if not _CHUNK.match(value):
            raise KeyError_(f"{value!r} is not a valid key chunk (lower-case letters, digits, _)")


L, LL = QueuePolicy.LATEST, QueuePolicy.LOSSLESS
IMAGE_BYTES = 8 << 20
JOINT_COMMAND_OWNERS: tuple[tuple[str, str], ...] = (
    ("eyes", "eyes"),
    ("head", "head"),
    ("torso", "torso"),
    ("left_arm", "arm"),
    ("right_arm", "arm"),
    ("legs", "walking"),
)
"""Which controller owns each ``cmd/joints/{group}`` and its ``motion/status/{limb}``."""

TOPICS: tuple[Topic, ...] = (
    # simulator
    Topic(
        CLOCK_TOPIC,
        Clock,
        200.0,
        "sim",
        L,
        "Sim time, every 5 ms right after the joint states; every service stamps with it and loops on it.",
    ),
    Topic(
        "sim/state",
        SimState,
        15.0,
        "sim",
        L,
        "Full kinematic state (qpos) for renderers in other processes, at the camera rate.",
    ),
    Topic("sim/joint_states", JointState, 200.0, "sim", L, "Measured joint positions, velocities, efforts."),
    Topic("sim/wrench/{hand}", Wrench, 200.0, "sim", L, "External wrench at a wrist F/T sensor.", HANDS),
    Topic(
        "sim/camera/rgb",
        CompressedImage,
        15.0,
        "camera",
        L,
        "Head camera colour image (JPEG), rendered from sim/state; decode with services.image_codec.",
        max_payload_bytes=IMAGE_BYTES,
    ),
    Topic(
        "sim/camera/depth",
        CompressedImage,
        15.0,
        "camera",
        L,
        "Head camera depth, z along the optical axis: 16-bit PNG in millimetres (0: no reading), lossless.",
        max_payload_bytes=IMAGE_BYTES,
    ),
    Topic("sim/camera/info", CameraCalibration, 15.0, "camera", L, "Head camera intrinsics."),
    Topic(
        "sim/tf", FrameTransforms, 50.0, "sim", L, "Robot frame transforms from the joint encoders (no ground truth)."
    ),
    Topic("sim/odom", Odometry, 50.0, "sim", L, "Base odometry (planar base mode) in frame odom."),
    Topic("sim/grasp/{hand}", GraspState, 10.0, "sim", L, "What each hand holds.", HANDS),
    Topic(
        "truth/{entity}",
        PoseInFrame,
        50.0,
        "sim",
        L,
        "Ground-truth pose in the world frame. Evaluation only.",
        TRUTH_ENTITIES,
        evaluation_only=True,
    ),
    # commands: each key (each instance of a placeholder) has one owner
    Topic(
        "cmd/joints/{group}",
        JointCommand,
        200.0,
        "eyes, head, torso, arm, walking",
        LL,
        "Joint position targets for one limb group.",
        LIMB_GROUPS,
        owners=JOINT_COMMAND_OWNERS,
    ),
    Topic(
        "cmd/base_velocity",
        BaseVelocity,
        None,
        "walking",
        LL,
        "Unicycle base command (v, ω) that the sim executes; the walking controller turns the planner's "
        "planner/base_velocity into it.",
    ),
    Topic("cmd/grasp", GraspCommand, None, "planner", LL, "Close or open a hand."),
    # BCI
    Topic("bci/eeg", EegChunk, 8.0, "eeg", LL, "Raw EEG chunks, 8 channels at 256 Hz."),
    Topic("bci/scores", SsvepScores, 8.0, "ssvep", L, "Per-stimulus SSVEP scores for each decoded window."),
    Topic("bci/intent", Intent, None, "ssvep", LL, "A confident selection of one stimulus."),
    Topic("ui/stimuli", StimulusSet, 1.0, "ui", LL, "Stimuli on offer (sent on change and once a second)."),
    Topic("ui/cue", CalibrationCue, None, "ui", LL, "Calibration block: the stimulus the user is cued to look at."),
    Topic(
        "ui/view",
        CompressedImage,
        15.0,
        "ui",
        L,
        "The HMD view with stimuli drawn (JPEG).",
        max_payload_bytes=IMAGE_BYTES,
    ),
    Topic(
        "user/attention",
        Attention,
        10.0,
        "user",
        LL,
        "Which stimulus the simulated user attends. Ground truth for the BCI.",
        evaluation_only=True,
    ),
    # vision, planning, motion
    Topic("vision/detections", Detections, 15.0, "vision", L, "Objects in the current camera frame."),
    Topic("vision/camera_pose", PoseInFrame, 15.0, "vision", L, "Camera pose in the SLAM map."),
    Topic(
        "vision/objects",
        MemorisedObjects,
        15.0,
        "vision",
        L,
        "Every object vision has localised, in the map, kept after it leaves the view (for the planner).",
    ),
    Topic(
        "vision/object_poses",
        PosesInFrame,
        15.0,
        "vision",
        L,
        "The memorised objects' map poses for Foxglove (same order as vision/objects).",
    ),
    Topic("planner/state", PlannerState, None, "planner", LL, "Task state machine."),
    Topic(
        "planner/base_velocity",
        BaseVelocity,
        None,
        "planner",
        LL,
        "The planner's velocity request (v, ω); the walking controller executes it step by step.",
    ),
    Topic("motion/goal/{limb}", MotionGoal, None, "planner", LL, "Motion goal for one limb controller.", LIMB_GROUPS),
    Topic(
        "motion/status/{limb}",
        MotionStatus,
        None,
        "eyes, head, torso, arm",
        LL,
        "Progress of the current motion goal.",
        LIMB_GROUPS,
        owners=JOINT_COMMAND_OWNERS,
    ),
    # diagnostics and lockstep
    Topic(HEARTBEAT_TOPIC, ServiceHealth, 1.0, "*", L, "Heartbeat with rejected/dropped counters."),
    Topic(
        "lockstep/ack",
        LockstepAck,
        None,
        "*",
        LL,
        "A lockstep participant has finished a tick (its name in the message); the sim waits for it.",
    ),
    Topic(
        "motion/demo/trial",
        DemonstrationTrial,
        None,
        "motion demonstration files",
        LL,
        "One human demonstration trial (seed 000): action, side, source, duration.",
    ),
    Topic(
        "motion/demo/pose",
        HumanPose,
        120.0,
        "motion demonstration files",
        LL,
        "Human wrist, head and torso per frame of a demonstration, with the fixated target.",
    ),
    Topic(
        "motion/demo/fixation",
        GazeFixation,
        None,
        "motion demonstration files",
        LL,
        "One gaze fixation of a demonstration.",
    ),
)


def check_namespace(namespace: str) -> None:
    if not _NAMESPACE.match(namespace):
        raise KeyError_(f"namespace {namespace!r} is not valid: use letters, digits, '_', '-', chunks joined by '/'")


def topic(name: str) -> Topic:
    """The registry row for a topic name such as ``sim/joint_states`` or ``cmd/joints/{group}``."""
    for t in TOPICS:
        if t.name == name:
            return t
    raise KeyError_(f"no topic named {name!r}; known: {[t.name for t in TOPICS]}")


def key_for(name: str, namespace: str = DEFAULT_NAMESPACE, param: str | None = None) -> str:
    """Concrete key of a registered topic: ``key_for("cmd/joints/{group}", param="head")``."""
    return topic(name).key(namespace, param)


def health_key(service: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """Liveliness token key of a service."""
    check_namespace(namespace)
    if not _CHUNK.match(service):
        raise KeyError_(f"service name {service!r} must be lower-case letters, digits, _")
    return f"{namespace}/{HEALTH_PREFIX}/{service}"


def health_wildcard(namespace: str = DEFAULT_NAMESPACE) -> str:
    check_namespace(namespace)
    return f"{namespace}/{HEALTH_PREFIX}/*"


def lockstep_token_key(participant: str, period_ns: int, namespace: str = DEFAULT_NAMESPACE) -> str:
    """Liveliness token of a lockstep participant: ``<ns>/lockstep/<participant>/<period_ns>``."""
    check_namespace(namespace)
    if not _CHUNK.match(participant):
        raise KeyError_(f"participant name {participant!r} must be lower-case letters, digits, _")
    if period_ns <= 0:
        raise KeyError_(f"a lockstep period must be positive, got {period_ns} ns")
    return f"{namespace}/{LOCKSTEP_PREFIX}/{participant}/{int(period_ns)}"


def lockstep_token_wildcard(namespace: str = DEFAULT_NAMESPACE) -> str:
    check_namespace(namespace)
    return f"{namespace}/{LOCKSTEP_PREFIX}/*/*"


def parse_lockstep_token(key: str, namespace: str = DEFAULT_NAMESPACE) -> tuple[str, int] | None:
    """``(participant, period_ns)`` of a lockstep token key, or ``None`` if it is not one."""
    rest = split_namespace(key, namespace)
    if rest is None:
        return None
    chunks = rest.split("/")
    if len(chunks) != 3 or chunks[0] != LOCKSTEP_PREFIX or not _CHUNK.match(chunks[1]) or not chunks[2].isdigit():
        return None
    return chunks[1], int(chunks[2])


def split_namespace(key: str, namespace: str) -> str | None:
    """The topic part of ``key`` if it lies in ``namespace``, else ``None``."""
    prefix = namespace + "/"
    return key[len(prefix) :] if key.startswith(prefix) else None


def topic_for_key(key: str, namespace: str = DEFAULT_NAMESPACE) -> Topic:
    """The registry row a concrete key belongs to; raises :class:`KeyError_` if none."""
    name = split_namespace(key, namespace)
    if name is None:
        raise KeyError_(f"key {key!r} is not in namespace {namespace!r}")
    matches = [t for t in TOPICS if t.match(name) is not False]
    if not matches:
        raise KeyError_(f"key {key!r} matches no registered topic")
    if len(matches) > 1:  # the registry is built so this cannot happen; a test checks it
        raise KeyError_(f"key {key!r} matches several topics: {[t.name for t in matches]}")
    return matches[0]


def evaluation_only_keys(namespace: str = DEFAULT_NAMESPACE) -> list[str]:
    """Every concrete key of an evaluation-only topic (their placeholders all list their values)."""
    keys = []
    for t in TOPICS:
        if t.evaluation_only:
            if t.placeholder is None:
                keys.append(t.key(namespace))
            else:
                assert t.choices is not None, f"evaluation-only {t.name} must list its instances"
                keys += [t.key(namespace, value) for value in t.choices]
    return keys


def topic_of_model(model: type[Message]) -> Topic:
    """The one topic that carries ``model``; raises :class:`KeyError_` if none or several do."""
    matches = [t for t in TOPICS if t.model is model]
    if len(matches) != 1:
        raise KeyError_(f"{model.__name__} is carried by {len(matches)} topics, not one: {[t.name for t in matches]}")
    return matches[0]


def model_for_schema_name(schema_name: str) -> type[Message]:
    """The model a recorded channel's schema name refers to (for replay and readers)."""
    for t in TOPICS:
        if t.model.schema_name == schema_name:
            return t.model
    raise KeyError_(f"no registered message type has schema name {schema_name!r}")


SERVICE_PREFIX = "srv"
"""Query/reply endpoints live at ``<ns>/srv/<name>``."""


def service_key(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """Key of a query/reply endpoint such as ``surrogate/srv/sim_snapshot``."""
    check_namespace(namespace)
    if not _CHUNK.match(name):
        raise KeyError_(f"endpoint name {name!r} must be lower-case letters, digits, _")
    return f"{namespace}/{SERVICE_PREFIX}/{name}"
