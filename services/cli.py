"""``surrogate``: one command, one sub-command per service or tool.

Each sub-command is a module with ``main(argv) -> int``; it is imported only when used, so
``surrogate --help`` is fast and a broken service does not break the others.
"""

from __future__ import annotations

import importlib
import sys

COMMANDS: dict[str, tuple[str, str]] = {
    # backbone
    "router": ("services.router.main", "run the Zenoh router every service connects to"),
    "up": ("services.supervisor.main", "start a stack file from compose/ (process manager)"),
    "record": ("services.recorder.main", "record the bus to MCAP under recordings/"),
    "replay": ("services.replay.main", "republish an MCAP recording with its original timing"),
    "topics": ("services.introspect.topics", "list live keys with their types and rates"),
    "echo": ("services.introspect.echo", "print the messages on a key"),
    "probe": ("services.introspect.probe", "a minimal service: liveliness token and heartbeat only"),
    "schemas": ("schemas.export", "export JSON Schemas and docs/topics.md from the registry"),
    "export": ("services.export.main", "write a recording's data in another format (`export eeg` -> EDF+)"),
    "demo": ("services.demo", "the README's main job"),
    "acl": ("services.acl.main", "generate router access control, credentials and TLS certificates"),
    "foxglove": ("services.foxglove.main", "watch the live bus in Foxglove (WebSocket bridge, URDF, layout)"),
    # simulation
    "sim": ("services.sim.main", "the MuJoCo simulator service (and `sim snapshot`)"),
    "camera": ("services.camera.main", "render the RGB-D head camera from the sim's state"),
    "vision": ("services.vision.main", "detections, RGB-D SLAM and the object memory from the head camera"),
    # BCI
    "eeg": ("services.eeg.main", "synthesise 8-channel EEG from what the user attends"),
    "ssvep": ("services.ssvep.main", "decode SSVEP from EEG into intents"),
    "lsl-out": ("services.lsl.out", "publish the bus's EEG, stimuli, attention and intents as LSL streams"),
    "ui": ("services.ui.main", "the HMD view and the stimuli on offer (and `ui snapshot`)"),
    "user": ("services.user.main", "the simulated user following a scenario script"),
    "cue-block": ("services.ui.cue_block", "the HMD of a calibration block: stimuli and cues (in place of ui)"),
    "cue-follower": ("services.user.cue_follower", "the simulated user of a calibration block (in place of user)"),
    "limb": ("services.limbs.main", "one limb controller (eyes, head, torso, arm) at 200 Hz"),
    "experiment": ("services.experiments.main", "run an experiment and write its report"),
}


def usage() -> str:
    width = max(len(name) for name in COMMANDS)
    lines = [
        "usage: surrogate COMMAND [ARGS...]",
        "",
        "Surrogate: a BCI-driven assistive humanoid on Zenoh.",
        "",
        "commands:",
    ]
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "`surrogate COMMAND --help` explains each."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"surrogate: unknown command {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module_name, _ = COMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            print(f"surrogate: {name!r} is not built yet ({module_name} is missing)", file=sys.stderr)
            return 2
        raise
    result = module.main(rest)
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
