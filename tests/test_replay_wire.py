"""Replay over the real router: a recording made by the recorder process, replayed by
``surrogate replay`` to a subscriber process, reproduces every message, in order, and ``--rate 2``
halves the time it takes. How closely replay keeps each message's place in time (5 ms) is a
wall-clock figure that a loaded machine can break, so ``benchmarks/replay_timing.py`` measures it."""

from __future__ import annotations

import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, surrogate_command
from mcap.reader import make_reader
from wire_peers import KEYS, peer_command, read_jsonl

from schemas.registry import key_for
from services.bus import open_bus
from services.config import BusConfig

N = 300
TOLERANCE_S = 5e-3


def record(env: dict[str, str], out: Path, tmp: Path) -> None:
    with open(tmp / "record.log", "wb") as log:
        recorder = subprocess.Popen(
            surrogate_command("record", "--out", str(out)), cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT
        )
        try:
            subprocess.run(
                peer_command(
                    "publish",
                    "--count",
                    str(N),
                    "--period-s",
                    "0.01",
                    "--log",
                    str(tmp / "sent.jsonl"),
                    "--wait-for",
                    "recorder",
                ),
                cwd=REPO,
                env=env,
                check=True,
                timeout=60,
                stdout=log,
                stderr=subprocess.STDOUT,
            )
        finally:
            recorder.send_signal(signal.SIGINT)
            assert recorder.wait(timeout=15) == 0


def replay(env: dict[str, str], router: BusConfig, recording: Path, rate: float, tmp: Path) -> list[dict[str, object]]:
    out = tmp / f"replayed_{rate}.jsonl"
    with open(tmp / f"replay_{rate}.log", "wb") as log, open_bus(router) as bus:
        subscriber = subprocess.Popen(
            peer_command("subscribe", "--expect", str(N), "--out", str(out), "--name", "replay_sink"),
            cwd=REPO,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        deadline = time.monotonic() + 20
        while "replay_sink" not in bus.alive_services(timeout=0.5):
            assert time.monotonic() < deadline, "subscriber did not come up"
        subprocess.run(
            surrogate_command("replay", str(recording), "--rate", str(rate)),
            cwd=REPO,
            env=env,
            check=True,
            timeout=60,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        assert subscriber.wait(timeout=20) == 0
    lines = read_jsonl(out)
    assert lines[0] == {"rejected": {}}
    return lines[1:]


def recorded_log_times(recording: Path) -> dict[tuple[str, int], int]:
    keys = [key_for(name, param=param) for name, param in KEYS]
    with open(recording, "rb") as stream:
        import json

        return {
            (c.topic, json.loads(m.data)["header"]["seq"]): m.log_time
            for _, c, m in make_reader(stream).iter_messages(topics=keys)
        }


def timing(received: list[dict[str, object]], log_ns: dict[tuple[str, int], int], rate: float) -> dict[str, float]:
    """How far each replayed message is from its recorded place in time, scaled by ``rate`` [s]."""
    got = {(str(r["key"]), int(r["seq"])): r for r in received}  # type: ignore[call-overload]
    order = sorted(got, key=lambda k: log_ns[k])
    recorded = np.array([log_ns[k] for k in order], dtype=np.int64)
    replayed = np.array([got[k]["receive_ns"] for k in order], dtype=np.int64)
    expected = (recorded - recorded[0]) * 1e-9 / rate
    actual = (replayed - replayed[0]) * 1e-9
    error = np.abs((actual - expected) - np.median(actual - expected))  # a constant latency does not matter
    return {
        "p50_s": float(np.median(error)),
        "p99_s": float(np.percentile(error, 99)),
        "max_s": float(error.max()),
        "duration_s": float(actual[-1]),
        "expected_duration_s": float(expected[-1]),
    }


@pytest.mark.slow
def test_replay_reproduces_every_message_in_order_and_scales_time(
    router: BusConfig, bus_env: dict[str, str], tmp_path: Path
) -> None:
    recording = tmp_path / "source.mcap"
    record(bus_env, recording, tmp_path)
    log_ns = recorded_log_times(recording)
    assert len(log_ns) == N
    sent = {(str(s["key"]), int(s["seq"])): s["payload"] for s in read_jsonl(tmp_path / "sent.jsonl")}  # type: ignore[call-overload]
    durations = {}
    for rate in (1.0, 2.0):
        received = replay(bus_env, router, recording, rate, tmp_path)
        got = {(str(r["key"]), int(r["seq"])): r for r in received}  # type: ignore[call-overload]
        assert len(received) == N and set(got) == set(sent), f"rate {rate}: replay lost or added messages"
        assert all(got[k]["payload"] == sent[k] for k in sent)
        per_key: dict[str, list[int]] = {}
        for r in received:
            per_key.setdefault(str(r["key"]), []).append(int(r["seq"]))  # type: ignore[call-overload]
        assert all(seqs == sorted(seqs) for seqs in per_key.values()), f"rate {rate}: a key's messages out of order"
        figures = timing(received, log_ns, rate)
        print(f"rate {rate}: timing error p50 {figures['p50_s'] * 1e3:.2f} ms, p99 {figures['p99_s'] * 1e3:.2f} ms")
        durations[rate] = figures["duration_s"]
        assert re.search(r"latest send ([0-9.]+) ms behind schedule", (tmp_path / f"replay_{rate}.log").read_text())
    # a ratio within one run, loose enough for a loaded machine: --rate 2 takes about half the time
    assert 0.35 < durations[2.0] / durations[1.0] < 0.65, durations
