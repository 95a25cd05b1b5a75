"""Ready means ready: a service's liveliness token appears only once its subscriptions exist, so a
publisher that sends the moment it sees the token loses nothing (100 tries on the real router)."""

from __future__ import annotations

import threading

from schemas.robot import GraspCommand
from services.bus import open_bus
from services.config import BusConfig
from services.runtime import alive_when_ready
from services.ticks import ticks

TRIES = 100


def test_a_message_sent_when_the_token_appears_is_received(router: BusConfig) -> None:
    lost = []
    with open_bus(router) as watcher:
        for i in range(TRIES):
            name = f"ready_{i}"
            appeared = threading.Event()
            unwatch = watcher.watch_liveliness(
                lambda service, alive, n=name, seen=appeared: alive and service == n and seen.set()
            )
            with open_bus(router) as service_bus:
                undeclare = alive_when_ready(service_bus, name)  # what service_main does
                stop = threading.Event()
                got = threading.Event()

                def service(bus=service_bus, stop=stop, got=got) -> None:  # type: ignore[no-untyped-def]
                    bus.subscribe("cmd/grasp", callback=lambda item: got.set())
                    for _ in ticks(bus, 0.01, stop):  # entering the loop says "ready"
                        pass

                thread = threading.Thread(target=service, daemon=True)
                thread.start()
                assert appeared.wait(10), f"try {i}: the token never appeared"
                pub = watcher.publisher("cmd/grasp")
                pub.publish(GraspCommand(header=pub.header(i), hand="left", action="grasp"))
                if not got.wait(5):
                    lost.append(i)
                stop.set()
                thread.join(timeout=5)
                undeclare()
            unwatch()
    assert not lost, f"{len(lost)} of {TRIES} messages sent on the token's appearance were lost: {lost[:10]}"
