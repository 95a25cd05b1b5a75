"""``surrogate ui``: the HMD view and the stimuli on offer.

Publishes ``ui/stimuli`` whenever the offered set changes and once a second, and ``ui/view``
(JPEG) at ``--view-rate-hz`` of sim time: the latest ``sim/camera/rgb`` image (or a plain
background when the sim is not running) with each stimulus drawn at its flicker luminance.
With ``--planner`` the stimuli are what ``planner/state`` calls for (its ``display`` and
``offer``: :mod:`services.ui.planner_offer`; stop always on offer). Otherwise they come from
``--scenario`` (YAML, the BCI experiments): a ``planner/state`` whose name matches a set in that
file switches to it. Either way an object or body-part stimulus whose target (or id)
``vision/detections`` reports with an image box is drawn over that box.

``surrogate ui snapshot --out view.png`` writes the current view as PNG (rendered locally from
the scenario when no ``ui`` service answers).
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading

import cv2
import numpy as np

from schemas.base import Message
from schemas.foxglove import CompressedImage, RawImage
from schemas.planner import PlannerState
from schemas.vision import Detections
from services.bus_api import Bus, BusError
from services.config import add_bus_arguments, bus_config_from_args
from services.logs import setup_logging
from services.runtime import service_main
from services.subscription import Received
from services.ticks import ticks
from services.ui.compose import encode_jpeg, write_png
from services.ui.config import UiConfig
from services.ui.offer import StimulusOffer, empty_menu
from services.ui.planner_offer import PlannerOffer
from services.ui.stimulus_file import ScenarioError, load_menu
from services.ui.view import render

log = logging.getLogger("surrogate.ui")
VIEW_FRAME = "hmd"
LOOP_PERIOD_S = 0.01
"""The loop's tick [s of sim time]: the view and the stimuli go out on the first tick they are due."""


def load_offer(cfg: UiConfig) -> tuple[StimulusOffer, str]:
    """The offer from the scenario file, or an empty one and the reason if it cannot be read."""
    try:
        menu = load_menu(cfg.scenario)
    except ScenarioError as exc:
        log.error("offering no stimuli: %s", exc)
        return StimulusOffer(empty_menu(cfg.scenario)), "no stimuli: scenario unreadable"
    log.info(
        "offering %s from %s: %s",
        menu.initial_set,
        menu.source,
        ", ".join(f"{s.id} {s.frequency_hz:g} Hz" for s in menu.sets[menu.initial_set]),
    )
    return StimulusOffer(menu), ""


def run(bus: Bus, cfg: UiConfig, stop: threading.Event) -> None:
    offer, note = (PlannerOffer(), "") if cfg.planner else load_offer(cfg)
    lock = threading.Lock()
    changed = threading.Event()
    changed.set()  # publish the first set at once

    def on_planner(item: Received[Message]) -> None:
        state = item.message
        assert isinstance(state, PlannerState)
        with lock:
            switched = offer.apply(state) if isinstance(offer, PlannerOffer) else offer.select(state.state)
            if switched:
                log.info("planner state %s: offering set %d (%s): %s", state.state, offer.set_id, offer.set_name,
                         ", ".join(f"{s.id} {s.frequency_hz:g} Hz" for s in offer.stimuli))  # fmt: skip
                changed.set()

    def on_detections(item: Received[Message]) -> None:
        detections = item.message
        assert isinstance(detections, Detections)
        with lock:
            offer.set_regions({d.object_id: d.bbox for d in detections.detections if d.bbox})

    detections_sub = bus.subscribe("vision/detections", callback=on_detections)
    camera_sub = bus.subscribe("sim/camera/rgb")
    planner_sub = bus.subscribe("planner/state", callback=on_planner)
    stimuli_pub = bus.publisher("ui/stimuli")
    view_pub = bus.publisher("ui/view")
    view_period_ns = int(1e9 / cfg.view_rate_hz)
    stimuli_period_ns = int(cfg.stimuli_period_s * 1e9)
    next_view_ns = next_stimuli_ns = 0
    try:
        for tick in ticks(bus, LOOP_PERIOD_S, stop, participant="ui"):
            now_ns = tick.stamp_ns
            if now_ns + stimuli_period_ns < next_stimuli_ns or now_ns + view_period_ns < next_view_ns:
                next_view_ns = next_stimuli_ns = now_ns  # time went backwards (replay loop, sim restart)
            if changed.is_set() or now_ns >= next_stimuli_ns:
                changed.clear()
                with lock:
                    stimuli_pub.publish(offer.message(stimuli_pub.header(now_ns, VIEW_FRAME)))
                next_stimuli_ns = now_ns + stimuli_period_ns
            if now_ns >= next_view_ns:
                latest = camera_sub.latest()
                camera = latest.message if latest is not None else None
                assert camera is None or isinstance(camera, CompressedImage | RawImage)
                with lock:
                    image = render(offer, camera, now_ns, cfg, note)
                header = view_pub.header(now_ns, VIEW_FRAME)
                view_pub.publish(
                    CompressedImage(
                        **CompressedImage.stamp_fields(header),
                        format="jpeg",  # type: ignore[arg-type]
                        data=encode_jpeg(image, cfg.jpeg_quality),
                    )
                )
                # stay on the frame grid, but after a stall never send the next frame sooner
                # than one period less a loop tick (a burst of stale-time frames)
                next_view_ns = max(next_view_ns + view_period_ns, now_ns + view_period_ns - int(LOOP_PERIOD_S * 1e9))
    finally:
        camera_sub.close()
        planner_sub.close()
        detections_sub.close()


# -- snapshot -------------------------------------------------------------------------------------
def snapshot_from_bus(bus: Bus, timeout_s: float) -> np.ndarray | None:
    """The next ``ui/view`` image as BGR, or ``None`` if none arrives within ``timeout_s``."""
    sub = bus.subscribe("ui/view")
    try:
        item = sub.recv(timeout=timeout_s)
    finally:
        sub.close()
    if item is None:
        return None
    view = item.message
    assert isinstance(view, CompressedImage)
    image = cv2.imdecode(np.frombuffer(view.data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        log.error("ui/view carried %d bytes that do not decode as %s", len(view.data), view.format)
    return image


def snapshot_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="surrogate ui snapshot",
        description="Write the HMD view as PNG: the live ui/view if a ui service "
        "is running, else the view rendered locally from --scenario.",
    )
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--scenario", default=UiConfig().scenario, help="scenario file for a local render")
    parser.add_argument("--time", type=float, default=0.0, help="sim time of a local render [s]")
    parser.add_argument("--timeout", type=float, default=3.0, help="how long to wait for ui/view [s]")
    parser.add_argument("--local", action="store_true", help="render locally without asking the bus")
    parser.add_argument("--log-level", default=None)
    add_bus_arguments(parser)
    args = parser.parse_args(argv)
    setup_logging("ui", args.log_level)
    if not args.out.lower().endswith(".png"):
        parser.error(f"--out must name a .png file, got {args.out}")
    if not args.local:
        from services.bus import open_bus

        try:
            with open_bus(bus_config_from_args(args)) as bus:
                bgr = snapshot_from_bus(bus, args.timeout)
        except BusError as exc:
            log.warning("no bus (%s); rendering locally", exc)
            bgr = None
        if bgr is not None:
            if not cv2.imwrite(args.out, bgr):
                log.error("could not write %s", args.out)
                return 1
            print(f"wrote {args.out} ({bgr.shape[1]}x{bgr.shape[0]}) from ui/view")
            return 0
        log.warning("no ui/view within %.1f s; rendering %s locally", args.timeout, args.scenario)
    cfg = UiConfig(scenario=args.scenario)
    try:
        menu = load_menu(cfg.scenario)
    except ScenarioError as exc:
        log.error("%s", exc)
        return 2
    image = render(StimulusOffer(menu), None, int(args.time * 1e9), cfg)
    try:
        write_png(image, args.out)
    except OSError as exc:
        log.error("%s", exc)
        return 1
    print(f"wrote {args.out} ({image.shape[1]}x{image.shape[0]}) rendered locally at t = {args.time:g} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] == "snapshot":
        return snapshot_main(args[1:])
    return service_main("ui", UiConfig, run, args, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
