"""kill -9 of ``surrogate up STACK``: how long until none of its services (nor anything in their
process groups) is left. Prints a table; ``--json PATH`` writes the figures.

  python benchmarks/orphans.py                                  # compose/demo.yaml --skip-missing
  python benchmarks/orphans.py --stack tests/stacks/no_orphans.yaml --json out/orphans.json

Starts the stack on a free port with its recordings in a temporary folder, waits until every
service is ready and 3 s more, SIGKILLs the supervisor and polls ``/proc`` every 10 ms for 5 s.
Linux only (``/proc``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from _bus_harness import REPO, free_port, surrogate, table, write_json

from services.supervisor.process import process_group_members


def measure(stack: Path, ready_timeout_s: float) -> dict[str, object]:
    recordings = tempfile.mkdtemp(prefix="orphans-")
    proc = subprocess.Popen(
        [
            *surrogate(
                "up", str(stack), "--skip-missing", "--colour", "never", "--connect", f"tcp/127.0.0.1:{free_port()}"
            )
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "SURROGATE_RECORDINGS": recordings, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(proc.stdout or []), daemon=True).start()
    deadline = time.monotonic() + ready_timeout_s
    while not any("services ready" in line for line in lines):
        if time.monotonic() > deadline or proc.poll() is not None:
            proc.kill()
            raise SystemExit("the stack did not become ready:\n" + "".join(lines[-30:]))
        time.sleep(0.1)
    time.sleep(3.0)
    pids = {m.group(1): int(m.group(2)) for m in re.finditer(r"started (\S+) \(pid (\d+)\)", "".join(lines))}
    groups = set(pids.values())
    before = len(process_group_members(groups))
    proc.kill()
    killed_at = time.monotonic()
    proc.wait()
    gone_after: dict[str, float] = {}
    while time.monotonic() - killed_at < 5.0:
        members = process_group_members(groups)
        for name, pid in pids.items():
            if name not in gone_after and pid not in members:
                gone_after[name] = time.monotonic() - killed_at
        if not members:
            break
        time.sleep(0.01)
    left = process_group_members(groups)
    for group in groups:  # whatever is left, so the machine is clean again
        with contextlib.suppress(ProcessLookupError):
            os.killpg(group, signal.SIGKILL)
    closed = [p.read_bytes().endswith(b"\x89MCAP0\r\n") for p in Path(recordings).glob("*.mcap")]
    return {
        "stack": str(stack),
        "services": len(pids),
        "processes_before_kill": before,
        "gone_after_s": {name: round(t, 3) for name, t in sorted(gone_after.items(), key=lambda kv: kv[1])},
        "all_gone_after_s": round(max(gone_after.values()), 3) if len(gone_after) == len(pids) else None,
        "left_after_5_s": sorted(left),
        "recordings_closed": closed,
    }


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--stack", type=Path, default=REPO / "compose" / "demo.yaml")
    parser.add_argument("--ready-timeout-s", type=float, default=240.0)
    parser.add_argument("--json", type=Path, metavar="PATH")
    args = parser.parse_args(argv)
    figures = measure(args.stack, args.ready_timeout_s)
    gone = figures["gone_after_s"]
    assert isinstance(gone, dict)
    print(table([[name, f"{t:.2f}"] for name, t in gone.items()], ["service", "gone after kill -9 [s]"]))
    print(
        f"\nall gone after {figures['all_gone_after_s']} s; left after 5 s: {figures['left_after_5_s'] or 'none'}; "
        f"recordings closed: {figures['recordings_closed']}"
    )
    if args.json:
        write_json(figures, args.json)
    return 0 if not figures["left_after_5_s"] else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
