"""The online BCI evaluation: a scripted session in the running stack, measured on sim time.

``run_online(args) -> dict`` starts the BCI stack as separate OS processes (router, clock
source, ui, eeg, ssvep, and the simulated user following ``--scenario``), or connects to a running
stack (``connect``), listens to ``user/attention`` (ground truth) and ``bci/intent``, and returns
the figures of :mod:`services.experiments.bci_online_metrics`: ``recognised_within_2_5s``,
``false_activations_per_min``, ``wrong_command_rate``, counts and the median delay from gaze
arrival to intent. ``surrogate experiment bci`` puts them under ``"online"``; standalone::

    python -m services.experiments.bci_online --rtf 1 --json benchmarks/results/bci_online.json
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from schemas.base import Message
from schemas.bci import Attention, Intent, SsvepScores
from schemas.robot import Clock
from services.bus_api import Bus
from services.config import BusConfig
from services.experiments.bci_online_metrics import AttentionEvent, IntentEvent, figures_of, score_session
from services.experiments.seeds import parse_seeds
from services.ssvep.online import CALIBRATED_DECODERS, HYBRID_DECODERS, OnlineDecoderConfig, calibration_method
from services.subscription import Received
from services.user.script import expected_duration_s, load_script

log = logging.getLogger("surrogate.experiment.bci_online")
REPO_ROOT = Path(__file__).resolve().parents[2]
STACK_SERVICES = ("ui", "eeg", "ssvep", "user")
DEFAULT_EEG = ("-m", "services.cli", "eeg")


class OnlineConfig(BaseModel):
    """What an online session runs and how it is scored."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    scenario: str = "compose/scenarios/bci_online.yaml"
    seed: int = Field(
        default=1000,
        ge=0,
        description="seed of the simulated user and the EEG subject (typical preset); "
        "seeds >= 1000 are subjects no decoder default was tuned on (development subjects are < 100)",
    )
    seeds: str = Field(
        default="",
        pattern=r"^[0-9,\- ]*$",
        description="several subject seeds (e.g. '1000-1002'): one session each, figures pooled; overrides seed",
    )
    rtf: float = Field(default=1.0, gt=0, description="sim seconds per wall second of the clock source")
    connect: str = Field(default="", description="router endpoint of a running stack: start nothing, only measure")
    duration_s: float = Field(
        default=0.0, ge=0, description="with connect: sim seconds to measure (0: until the user exits)"
    )
    eeg_command: tuple[str, ...] = DEFAULT_EEG
    """How to start the EEG source (arguments of the Python interpreter); tests substitute a stand-in."""
    ssvep_command: tuple[str, ...] = ("-m", "services.cli", "ssvep")
    eeg_args: tuple[str, ...] = ()
    """Extra flags for ``surrogate eeg`` (e.g. ``--preset typical``)."""
    ssvep_args: tuple[str, ...] = ()
    decoder: str = Field(
        default="fbcca",
        pattern=r"^(fbcca|cca|etrca|etrca\+fbcca|tdca|tdca\+fbcca)$",
        description="ssvep decoder; the calibrated ones (etrca, tdca, etrca+fbcca, tdca+fbcca) first run "
        "`surrogate ssvep calibrate` for the same "
        "subject seed (its own session seed) and pass --decoder ... --model to the ssvep service",
    )
    user_args: tuple[str, ...] = ()
    ui_args: tuple[str, ...] = ("--view-rate-hz", "5")
    within_s: float = Field(default=2.5, gt=0)
    late_grace_s: float = Field(
        default=1.0, ge=0, description="an intent this soon after the gaze left still counts for it [s]"
    )
    warmup_s: float = Field(
        default=30.0,
        ge=0,
        description="sim seconds ignored at the start: the decoder's rest calibration (ssvep --rest-calibration-s) [s]",
    )
    ready_timeout_s: float = Field(default=90.0, gt=0, description="wall seconds to wait for every service's token")
    log_dir: str = Field(default="", description="where child processes write their logs (default: a temp dir)")


def config_from(args: object) -> OnlineConfig:
    """An :class:`OnlineConfig` from an argparse namespace, a mapping, or a config.

    Reads the fields of :class:`OnlineConfig` by name; ``online_<field>`` wins over ``<field>`` (so
    a shared parser can keep, say, its offline ``--seed`` apart); other names are ignored; ``None``
    keeps the default; ``*_args`` may be one string of flags."""
    if isinstance(args, OnlineConfig):
        return args
    values: Mapping[str, Any] = args if isinstance(args, Mapping) else vars(args)
    chosen: dict[str, Any] = {}
    for name in OnlineConfig.model_fields:
        for key in (name, f"online_{name}"):
            if values.get(key) is not None:
                chosen[name] = values[key]
    for name in ("eeg_args", "ssvep_args", "user_args", "ui_args", "eeg_command", "ssvep_command"):
        if isinstance(chosen.get(name), str):
            chosen[name] = tuple(str(chosen[name]).split())
    return OnlineConfig(**chosen)


# -- what the session sees ------------------------------------------------------------------------
@dataclass
class SessionLog:
    """Everything the evaluation heard, on sim time [s]."""

    attention: list[AttentionEvent] = field(default_factory=list)
    intents: list[IntentEvent] = field(default_factory=list)
    intent_details: list[Intent] = field(default_factory=list)
    scores: int = 0
    first_clock_s: float | None = None
    last_clock_s: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def attach(self, bus: Bus) -> list[Any]:
        def on_attention(item: Received[Message]) -> None:
            msg = item.message
            assert isinstance(msg, Attention)
            with self.lock:
                self.attention.append(AttentionEvent(msg.header.stamp_ns * 1e-9, msg.stimulus_id, msg.intention))

        def on_intent(item: Received[Message]) -> None:
            msg = item.message
            assert isinstance(msg, Intent)
            with self.lock:
                self.intents.append(IntentEvent(msg.header.stamp_ns * 1e-9, msg.stimulus_id))
                self.intent_details.append(msg)
            log.info(
                "intent %s at t = %.2f s (confidence %.2f)", msg.stimulus_id, msg.header.stamp_ns * 1e-9, msg.confidence
            )

        def on_scores(item: Received[Message]) -> None:
            assert isinstance(item.message, SsvepScores)
            with self.lock:
                self.scores += 1

        def on_clock(item: Received[Message]) -> None:
            msg = item.message
            assert isinstance(msg, Clock)
            with self.lock:
                now = msg.header.stamp_ns * 1e-9
                if self.first_clock_s is None:
                    self.first_clock_s = now
                self.last_clock_s = max(self.last_clock_s, now)

        return [
            bus.subscribe("user/attention", callback=on_attention),
            bus.subscribe("bci/intent", callback=on_intent),
            bus.subscribe("bci/scores", callback=on_scores),
            bus.subscribe("sim/clock", callback=on_clock),
        ]


# -- the processes --------------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_router(endpoint: str, timeout_s: float) -> None:
    """Block until something accepts TCP connections at ``tcp/HOST:PORT``."""
    host, port = endpoint.removeprefix("tcp/").rsplit(":", 1)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex((host, int(port))) == 0:
                return
        time.sleep(0.05)
    raise RuntimeError(f"no router listening at {endpoint} after {timeout_s:.0f} s")


class Processes:
    """Child processes of the session, stopped in reverse order (SIGTERM, then SIGKILL)."""

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir = log_dir
        self.env = env
        self.children: list[tuple[str, subprocess.Popen[bytes]]] = []

    def start(self, name: str, argv: list[str]) -> subprocess.Popen[bytes]:
        out = (self.log_dir / f"{name}.log").open("wb")
        proc = subprocess.Popen(
            [sys.executable, *argv], cwd=REPO_ROOT, env=self.env, stdout=out, stderr=subprocess.STDOUT
        )
        out.close()
        self.children.append((name, proc))
        log.info("started %s (pid %d): %s", name, proc.pid, " ".join(argv))
        return proc

    def exited(self) -> list[tuple[str, int]]:
        return [(n, p.returncode) for n, p in self.children if p.poll() is not None]

    def stop(self, timeout_s: float = 5.0) -> None:
        for name, proc in reversed(self.children):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=timeout_s)
                except subprocess.TimeoutExpired:
                    log.warning("%s did not stop within %.0f s; killing it", name, timeout_s)
                    proc.kill()
                    proc.wait()


def wait_for_tokens(bus: Bus, names: tuple[str, ...], timeout_s: float, processes: Processes | None) -> None:
    deadline = time.monotonic() + timeout_s
    missing: set[str] = set(names)
    while time.monotonic() < deadline:
        missing = set(names) - bus.alive_services(timeout=0.5)
        if not missing:
            return
        if processes is not None and processes.exited():
            break
        time.sleep(0.2)
    crashed = processes.exited() if processes else []
    detail = f"; exited: {crashed} (logs in {processes.log_dir})" if processes and crashed else ""
    raise RuntimeError(f"services not up after {timeout_s:.0f} s: {sorted(missing)}{detail}")


def cli(*args: str) -> list[str]:
    return ["-m", "services.cli", *args]


# -- the session ----------------------------------------------------------------------------------
def run_online(args: object) -> dict[str, Any]:
    """Run (or attach to) the scripted online session(s) and return the figures (see module doc).

    With ``seeds`` (e.g. ``"1000-1002"``) one session per subject seed, one after the other; the
    figures are then pooled over every session's commands and rest (not a mean of per-session
    rates), and each session's own figures are under ``"sessions"``."""
    cfg = config_from(args)
    if not cfg.seeds:
        return _run_session(cfg)
    if cfg.connect:
        raise ValueError("seeds runs its own stacks: it cannot be combined with connect")
    base_dir = Path(cfg.log_dir) if cfg.log_dir else Path(tempfile.mkdtemp(prefix="bci_online_"))
    sessions = []
    for seed in parse_seeds(cfg.seeds):
        log.info("online session of subject seed %d (%s)", seed, cfg.decoder)
        sessions.append(
            _run_session(cfg.model_copy(update={"seed": seed, "seeds": "", "log_dir": str(base_dir / f"seed{seed}")}))
        )
    return pooled_sessions(sessions)


def pooled_sessions(sessions: list[dict[str, Any]]) -> dict[str, Any]:
    """Figures of several sessions pooled over their commands and rest, with each session's own."""
    n = sum(s["n_commands"] for s in sessions)
    during = sum(s["n_intents_during_commands"] for s in sessions)
    rest_min = sum(s["rest_minutes"] for s in sessions)
    delays = sorted(c["delay_s"] for s in sessions for c in s["commands"] if c["delay_s"] is not None)
    counts = ("n_commands", "n_recognised", "n_recognised_within", "n_wrong", "n_intents_during_commands")
    figures: dict[str, Any] = {k: sum(s[k] for s in sessions) for k in (*counts, "n_false_activations", "n_repeats")}
    figures.update(
        recognised_within_2_5s=figures["n_recognised_within"] / n if n else 0.0,
        false_activations_per_min=figures["n_false_activations"] / rest_min if rest_min else 0.0,
        wrong_command_rate=figures["n_wrong"] / during if during else 0.0,
        recognised_fraction=figures["n_recognised"] / n if n else 0.0,
        median_delay_s=statistics.median(delays) if delays else None,
        rest_minutes=rest_min,
        seeds=[s["seed"] for s in sessions],
        decoder=sessions[0]["decoder"] if sessions else "",
        sessions=sessions,
    )
    return figures


def _run_session(cfg: OnlineConfig) -> dict[str, Any]:
    steps = load_script(cfg.scenario)  # fails here, with the file's problem, before anything starts
    from services.bus import open_bus

    log_dir = Path(cfg.log_dir) if cfg.log_dir else Path(tempfile.mkdtemp(prefix="bci_online_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    processes: Processes | None = None
    endpoint = cfg.connect or f"tcp/127.0.0.1:{free_port()}"
    env = {**os.environ, "SURROGATE_CONNECT": endpoint, "SURROGATE_LOG": os.environ.get("SURROGATE_LOG", "INFO")}
    session = SessionLog()
    user_proc = None
    wall_start = time.monotonic()
    try:
        if not cfg.connect:
            processes = Processes(log_dir, env)
            processes.start("router", cli("router", "--listen", endpoint))
            wait_for_router(endpoint, 20.0)
        with open_bus(BusConfig(connect=(endpoint,), wait_for_router_s=20.0)) as bus:
            subscriptions = session.attach(bus)
            if processes is not None:
                seed = str(cfg.seed)
                processes.start("ui", cli("ui", "--scenario", cfg.scenario, *cfg.ui_args))
                seeds = ["--subject-seed", seed, "--session-seed", seed] if cfg.eeg_command == DEFAULT_EEG else []
                processes.start("eeg", [*cfg.eeg_command, *seeds, *cfg.eeg_args])
                decoder_args = (
                    [] if cfg.decoder == "fbcca" else ["--decoder", cfg.decoder]
                )  # fbcca: the service default
                if cfg.decoder in CALIBRATED_DECODERS:
                    method = calibration_method(cfg.decoder)
                    model = log_dir / f"{method}_subject{seed}.npz"
                    # the hybrids classify the decoder's default window; eTRCA or TDCA alone keeps the calibration's
                    hybrid = cfg.decoder in HYBRID_DECODERS
                    window = ["--window-s", str(OnlineDecoderConfig().window_s)] if hybrid else []
                    calibrate = cli(
                        "ssvep", "calibrate", "--method", method, "--subject-seed", seed, *window, "--out", str(model)
                    )
                    subprocess.run(
                        [sys.executable, *calibrate],
                        check=True,
                        env=env,
                    )
                    decoder_args += ["--model", str(model)]
                processes.start("ssvep", [*cfg.ssvep_command, *decoder_args, *cfg.ssvep_args])
                user_proc = processes.start(
                    "user", cli("user", "--scenario", cfg.scenario, "--seed", seed, "--exit-when-done", *cfg.user_args)
                )
                wait_for_tokens(bus, STACK_SERVICES, cfg.ready_timeout_s, processes)
                processes.start("clock_source", ["-m", "services.experiments.clock_source", "--rtf", str(cfg.rtf)])
            expected_s = expected_duration_s(steps, per_command_s=4.0)
            wall_limit_s = 3.0 * (cfg.duration_s or expected_s) / cfg.rtf + 120.0
            log.info(
                "session of %d steps, about %.0f s of sim time (rtf %.2f); logs in %s",
                len(steps),
                expected_s,
                cfg.rtf,
                log_dir,
            )
            end_s = _wait_for_end(cfg, session, user_proc, processes, wall_start + wall_limit_s)
            for sub in subscriptions:
                sub.close()
    finally:
        if processes is not None:
            processes.stop()
    return _score(cfg, session, end_s, log_dir, time.monotonic() - wall_start)


def _wait_for_end(
    cfg: OnlineConfig,
    session: SessionLog,
    user_proc: subprocess.Popen[bytes] | None,
    processes: Processes | None,
    wall_deadline: float,
) -> float:
    """Sim time [s] at which the session ended: the user finished its script, or ``duration_s`` passed."""
    while time.monotonic() < wall_deadline:
        with session.lock:
            now_s, first_s = session.last_clock_s, session.first_clock_s
        if user_proc is not None and user_proc.poll() is not None:
            if user_proc.returncode != 0:
                raise RuntimeError(f"the simulated user exited with code {user_proc.returncode}; see its log")
            time.sleep(0.3)  # let the last messages arrive
            return now_s
        if processes is not None:
            crashed = [(n, rc) for n, rc in processes.exited() if n != "user"]
            if crashed:
                raise RuntimeError(
                    f"stack process(es) exited during the session: {crashed} (logs in {processes.log_dir})"
                )
        if cfg.duration_s and first_s is not None and now_s - first_s >= cfg.duration_s:
            return now_s
        time.sleep(0.1)
    raise TimeoutError("the online session did not finish in time (is the clock running? is the user scripted?)")


def _score(cfg: OnlineConfig, session: SessionLog, end_s: float, log_dir: Path, wall_s: float) -> dict[str, Any]:
    with session.lock:
        attention, intents = list(session.attention), list(session.intents)
    if not attention:
        raise RuntimeError("no user/attention heard during the session: is the user running?")
    start_s = attention[0].stamp_s + cfg.warmup_s
    score = score_session(attention, intents, start_s, end_s, cfg.late_grace_s)
    figures: dict[str, Any] = figures_of(score, end_s - start_s, cfg.within_s, cfg.late_grace_s)
    figures["false_activation_times_s"] = [round(i.stamp_s, 3) for i in score.false_activations]
    commands = [
        {
            "stimulus_id": s.stimulus_id,
            "intention": s.intention,
            "gaze_arrival_s": round(s.arrival_s, 3),
            "gaze_left_s": round(s.end_s, 3),
            "delay_s": None if s.first_correct_delay_s is None else round(s.first_correct_delay_s, 3),
            "intents": [i.stimulus_id for i in s.intents],
        }
        for s in score.segments
    ]
    figures.update(
        {
            "scores_received": session.scores,
            "wall_s": round(wall_s, 1),
            "rtf": cfg.rtf,
            "seed": cfg.seed,
            "decoder": cfg.decoder,
            "scenario": cfg.scenario,
            "log_dir": str(log_dir),
            "commands": commands,
        }
    )
    return figures


def format_table(figures: Mapping[str, Any]) -> str:
    """A readable summary of :func:`run_online`'s figures, with the issue's targets."""
    median = figures.get("median_delay_s")
    rows = [
        (
            "recognised within 2.5 s of gaze arrival",
            f"{100 * figures['recognised_within_2_5s']:.1f} %",
            f"{figures['n_recognised_within']}/{figures['n_commands']}",
            ">= 85 %",
        ),
        (
            "false activations per minute of rest",
            f"{figures['false_activations_per_min']:.2f}",
            f"{figures['n_false_activations']} in {figures['rest_minutes']:.1f} min",
            "<= 0.3",
        ),
        (
            "wrong commands",
            f"{100 * figures['wrong_command_rate']:.1f} %",
            f"{figures['n_wrong']}/{figures['n_intents_during_commands']}",
            "<= 1 %",
        ),
        (
            "median delay gaze arrival -> intent",
            "-" if median is None else f"{median:.2f} s",
            f"{figures['n_recognised']} recognised",
            "",
        ),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{'online BCI':<{width}}  {'measured':>9}  {'counts':<22}  target"]
    lines += [f"{a:<{width}}  {b:>9}  {c:<22}  {d}" for a, b, c, d in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m services.experiments.bci_online",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    defaults = OnlineConfig()
    parser.add_argument("--scenario", default=defaults.scenario)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument(
        "--seeds", default="", help="several subjects, one session each, pooled (e.g. 1000-1002 or 1000,1005)"
    )
    parser.add_argument("--rtf", type=float, default=defaults.rtf)
    parser.add_argument("--connect", default="", help="measure a running stack at this router endpoint")
    parser.add_argument("--duration-s", type=float, default=0.0)
    parser.add_argument("--eeg-args", default="", help="extra flags for surrogate eeg, one string")
    parser.add_argument(
        "--decoder",
        default=defaults.decoder,
        help="fbcca (training-free default), cca, or a calibrated decoder: etrca, tdca, etrca+fbcca, tdca+fbcca "
        "(these run the calibration block first)",
    )
    parser.add_argument("--ssvep-args", default="", help="extra flags for surrogate ssvep, one string")
    parser.add_argument("--user-args", default="", help="extra flags for surrogate user, one string")
    parser.add_argument("--warmup-s", type=float, default=defaults.warmup_s)
    parser.add_argument("--log-dir", default="")
    parser.add_argument("--json", default="benchmarks/results/bci_online.json", help="where to write the figures")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)-7s %(name)s: %(message)s")
    figures = run_online(args)
    print(format_table(figures))
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"online": figures}, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
