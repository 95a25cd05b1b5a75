"""Lockstep makes a closed loop reproducible: the same seeded run twice, once with two CPU burners
beside it, gives identical recordings of everything on sim time (joint states, commands, frames).

The loop: ``surrogate sim --lockstep`` (camera on: ``surrogate camera`` renders sim/state at
15 Hz), and a 200 Hz stand-in controller tracking a sinusoid with feedback on the measured joints,
each its own process on a real router, recorded by the recorder, run by the experiment harness.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import pytest
from ssvep_sessions import short_scenario

from schemas.foxglove import CompressedImage
from schemas.robot import JointCommand, JointState
from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack, service

pytestmark = pytest.mark.slow
SIM_SECONDS = 1.0


def closed_loop(out_dir: Path, name: str) -> RunSpec:
    sim = service(
        "surrogate", "sim", "--lockstep", "--lockstep-wait-for", "camera,standin_head", "--rtf", "0",
        "--duration-s", str(SIM_SECONDS),
    )  # fmt: skip
    return RunSpec(
        name=name,
        services={
            "standin_head": service("python", "-m", "services.experiments.standin_controller", "--group", "head"),
            "camera": service("surrogate", "camera"),
            "sim": sim.model_copy(update={"depends_on": ["router", "recorder", "standin_head", "camera"]}),
        },
        out_dir=out_dir,
        may_exit=("sim",),
        wall_timeout_s=600,
    )


def sim_done(ctx: RunContext) -> bool:
    return ctx.exited("sim") == 0


def on_sim_time(recording: Path) -> dict[str, list[tuple[int, str]]]:
    """Per topic: (sim stamp, content) in stamp order; frames by digest."""
    out: dict[str, list[tuple[int, str]]] = {"joints": [], "commands": [], "rgb": [], "depth": []}
    for item in read_recording(
        recording, {"sim/joint_states", "cmd/joints/{group}", "sim/camera/rgb", "sim/camera/depth"}
    ):
        m = item.message
        if isinstance(m, JointState):
            out["joints"].append((m.header.stamp_ns, m.model_dump_json()))
        elif isinstance(m, JointCommand):
            out["commands"].append((m.header.stamp_ns, m.model_dump_json()))
        elif isinstance(m, CompressedImage):
            out[item.topic.rsplit("/", 1)[-1]].append((m.timestamp.to_ns(), hashlib.sha256(m.data).hexdigest()))
    return {k: sorted(v) for k, v in out.items()}


def burners(n: int) -> list[subprocess.Popen[bytes]]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def test_two_lockstep_runs_record_the_same_closed_loop_whatever_the_load(tmp_path: Path) -> None:
    quiet = run_stack(closed_loop(tmp_path, "quiet"), sim_done)
    load = burners(2)
    try:
        loaded = run_stack(closed_loop(tmp_path, "loaded"), sim_done)
    finally:
        for p in load:
            p.kill()
            p.wait()
    a, b = on_sim_time(quiet.recording), on_sim_time(loaded.recording)
    n_states = round(SIM_SECONDS * 200) + 1
    assert len(a["joints"]) >= n_states - 1, f"{len(a['joints'])} joint states recorded, {n_states} expected"
    assert len(a["commands"]) >= n_states - 2
    assert len(a["rgb"]) >= round(SIM_SECONDS * 15)
    for key in a:
        assert len(a[key]) == len(b[key]), f"{key}: {len(a[key])} vs {len(b[key])} messages"
        first = next((i for i, (x, y) in enumerate(zip(a[key], b[key], strict=True)) if x != y), None)
        assert first is None, f"{key} differ from message {first} on: {a[key][first]} vs {b[key][first]}"
    # the controller closed the loop: the head moved (and so every state depended on the commands)
    positions = {JointState.model_validate_json(j).position[0] for _, j in a["joints"]}
    assert len(positions) > 100
    print(f"quiet run: rtf {quiet.real_time_factor:.2f}; with two burners: rtf {loaded.real_time_factor:.2f}")


def everything_on_sim_time(recording: Path) -> dict[str, list[tuple[int, str]]]:
    """Every message but the wall-clock heartbeats, per topic, in stamp order."""
    out: dict[str, list[tuple[int, str]]] = {}
    for item in read_recording(recording):
        if item.topic.startswith("diag/"):
            continue
        stamp = item.message.header.stamp_ns  # type: ignore[attr-defined]
        out.setdefault(item.key, []).append((stamp, item.message.model_dump_json()))
    return {k: sorted(v) for k, v in out.items()}


def test_two_lockstep_bci_sessions_record_the_same_thing_whatever_the_load(tmp_path: Path) -> None:
    """The whole BCI chain (ui, simulated user, EEG synthesis, decoder) on the lockstep clock: every
    stimulus set, gaze, EEG chunk, score and intent is the same in both runs, to the byte."""
    from services.experiments.bci_online import OnlineConfig, run_online

    # 5 s of rest calibration (not 10): the decoder is calibrated before the first command all the
    # same, and what is compared is every message, not how well it decodes
    scenario = short_scenario(tmp_path / "short.yaml", ["go: left", "select: stop"], first_rest_s=6, last_rest_s=2)

    def session(name: str) -> dict[str, object]:
        cfg = OnlineConfig(
            scenario=scenario, seed=3, rtf=0.0, warmup_s=5.0, ssvep_args=("--rest-calibration-s", "5"),
            log_dir=str(tmp_path / name),
        )  # fmt: skip
        return run_online(cfg)

    quiet = session("quiet")
    load = burners(2)
    try:
        loaded = session("loaded")
    finally:
        for p in load:
            p.kill()
            p.wait()
    a = everything_on_sim_time(Path(str(quiet["recording"])))
    b = everything_on_sim_time(Path(str(loaded["recording"])))
    # the session ends when the user has finished its script; until the harness has stopped the
    # stack the clock runs on without it, for however long that takes: compare the session
    end = min(a["surrogate/user/attention"][-1][0], b["surrogate/user/attention"][-1][0])
    a, b = ({k: [m for m in v if m[0] <= end] for k, v in run.items()} for run in (a, b))
    assert set(a) == set(b)
    for key in ("surrogate/bci/eeg", "surrogate/user/attention", "surrogate/ui/stimuli", "surrogate/bci/scores"):
        assert len(a[key]) > 10, f"{key}: only {len(a[key])} messages"
    for key in sorted(a):
        first = next((i for i, (x, y) in enumerate(zip(a[key], b[key], strict=False)) if x != y), None)
        assert len(a[key]) == len(b[key]) and first is None, (
            f"{key}: {len(a[key])} vs {len(b[key])} messages, first difference at {first}"
        )
    assert quiet["n_commands"] == loaded["n_commands"] == 2
