"""How fast a recording of the demo stack grows when the camera delivers every frame.

In real time on this shared 2-core machine the camera reaches 2-8 of its 15 frames per second,
so a real-time recording understates what a faster machine records. This runs the services of
``compose/demo.yaml`` in lockstep instead (``sim --lockstep --rtf 0``: the sim waits for every
participant, the camera among them, so every 15 Hz frame is rendered and published), with the
demo stack's recorder flags (its ``--decimate``), for ``--sim-seconds``, and reads the file:

- ``recorded_mb_per_sim_s``: the file's size per second of sim time, i.e. MB/s at real time
  on a machine that keeps up (every stamp in the file is sim time; the rate is independent of
  how slowly this machine ran);
- ``json_mb_per_sim_s_by_key``: each key's message bytes per sim second, before chunk compression;
- ``camera_frames_per_sim_s``: colour frames published (recorded + left out by ``--decimate``)
  and recorded, per sim second.

``--no-decimate`` records everything, for comparison.

    python benchmarks/recording_size.py [--sim-seconds 10] [--no-decimate] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bus_harness import REPO, RESULTS, write_json
from stack_rtf import demo_recorder_flags


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sim-seconds", type=float, default=10.0, help="sim time recorded")
    parser.add_argument("--no-decimate", action="store_true", help="record every message")
    parser.add_argument("--json", type=Path, default=RESULTS / "recording_size.json")
    args = parser.parse_args(argv)

    from mcap.reader import make_reader

    from schemas.registry import topic
    from services.experiments.harness import RunContext, RunSpec, run_stack, service
    from services.supervisor.stack import load_stack, select

    demo = load_stack(REPO / "compose" / "demo.yaml")
    recorder_args = () if args.no_decimate else demo_recorder_flags(demo.services["recorder"].command)
    services = dict(select(demo, [], ["router", "recorder"]).services)
    sim = service(
        "surrogate", "sim", "--lockstep", "--lockstep-wait-for", "camera", "--rtf", "0",
        "--duration-s", str(args.sim_seconds),
    )  # fmt: skip
    # the camera first (it waits for sim/state), then the sim, which waits for its token
    services["camera"] = services["camera"].model_copy(update={"depends_on": ["router", "recorder"]})
    services["sim"] = sim.model_copy(update={"depends_on": ["router", "recorder", "camera"]})

    def sim_done(ctx: RunContext) -> bool:
        return ctx.exited("sim") == 0

    with tempfile.TemporaryDirectory() as tmp:
        spec = RunSpec(
            name="recording_size",
            services=services,
            out_dir=Path(tmp),
            may_exit=("sim",),
            env={"SCENARIO": "compose/scenarios/bci_directions.yaml"},
            recorder_args=recorder_args,
            wall_timeout_s=1800,
        )
        print(f"demo stack in lockstep for {args.sim_seconds:g} s of sim time, recorder {recorder_args} ...")
        outcome = run_stack(spec, sim_done, progress_every_s=10.0)
        size = outcome.recording.stat().st_size
        key_bytes: dict[str, int] = {}
        stamps: list[int] = []
        rgb_key = topic("sim/camera/rgb").key()
        rgb_recorded = 0
        with open(outcome.recording, "rb") as stream:
            reader = make_reader(stream)
            clock_key = topic("sim/clock").key()
            for _, channel, message in reader.iter_messages():
                key_bytes[channel.topic] = key_bytes.get(channel.topic, 0) + len(message.data)
                if channel.topic == clock_key:
                    stamps.append(message.publish_time)
                rgb_recorded += channel.topic == rgb_key
            summary = {m.name: dict(m.metadata) for m in reader.iter_metadata()}["surrogate.recording_summary"]
    sim_s = (max(stamps) - min(stamps)) * 1e-9
    rgb_left_out = json.loads(summary.get("decimated_per_key", "{}")).get(rgb_key, 0)
    figures: dict[str, object] = {
        "sim_seconds": round(sim_s, 2),
        "wall_seconds": round(outcome.wall_s, 1),
        "recorder_args": list(recorder_args),
        "recorded_mb_per_sim_s": round(size / sim_s / 1e6, 3),
        "camera_frames_per_sim_s": {
            "published": round((rgb_recorded + rgb_left_out) / sim_s, 2),
            "recorded": round(rgb_recorded / sim_s, 2),
        },
        "json_mb_per_sim_s_by_key": {
            k: round(b / sim_s / 1e6, 3) for k, b in sorted(key_bytes.items(), key=lambda kv: -kv[1]) if b / sim_s > 1e4
        },
    }
    print(json.dumps(figures, indent=2))
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
