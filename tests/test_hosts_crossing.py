"""What crossed between hosts, counted from two recordings: sequence gaps and link losses on
synthetic records, and a real MCAP written and read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.hosts.crossing import KeyRecord, compare, is_numbered, one_way_latency_ns, read_keys, sequence_gaps
from services.hosts.netns import TwoHosts, why_not_available


def test_sequence_gaps_count_what_is_missing_between_first_and_last() -> None:
    assert sequence_gaps([]) == 0
    assert sequence_gaps([5, 6, 7]) == 0
    assert sequence_gaps([0, 1, 4, 5, 9]) == 5
    assert sequence_gaps([3, 3, 4, 6]) == 1  # duplicates ignored
    assert is_numbered([2, 0, 1]) and not is_numbered([0, 2]) and not is_numbered([7])


def test_compare_separates_loss_on_the_link_from_loss_before_it() -> None:
    rng = np.random.default_rng(3)
    published = np.arange(1000)
    witness_lost = set(rng.choice(published, 30, replace=False).tolist())  # lost before the link
    witness = [int(q) for q in published if q not in witness_lost]
    cut = set(range(400, 500))  # lost crossing: the cable cut
    far = [q for q in published.tolist() if q not in cut and q not in witness_lost and q not in {17, 803}]
    sender = {"k": KeyRecord(witness, [q * 1000 for q in witness])}
    receiver = {"k": KeyRecord(far, [q * 1000 + 50 for q in far])}
    (c,) = compare(sender, receiver, ["k"], (400 * 1000, 499 * 1000))
    assert c.expected == 1000 and c.received == len(far)
    assert c.gaps == 1000 - len(far)
    assert c.lost_on_link == len((cut | {17, 803}) - witness_lost)
    assert c.lost_in_window == len(cut - witness_lost)
    assert np.all(one_way_latency_ns(sender["k"], receiver["k"]) == 50)
    outside = one_way_latency_ns(sender["k"], receiver["k"], (0, 499_999))
    assert outside.size == len([q for q in far if q >= 500]) and np.all(outside == 50)


def test_a_key_that_never_arrived_is_all_lost() -> None:
    (c,) = compare({"k": KeyRecord([0, 1, 2], [0, 1, 2])}, {}, ["k"], (0, 10))
    assert (c.received, c.lost_on_link, c.lost_in_window) == (0, 3, 3)


def test_read_keys_gives_back_every_message_of_a_recording(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "r.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema("s", "jsonschema", b'{"type": "object"}')
        channels = {k: writer.register_channel(k, "json", schema) for k in ("a", "b")}
        for seq in (0, 1, 3):
            writer.add_message(channels["a"], 100 + seq, b"{}", 0, seq)
        writer.add_message(channels["b"], 7, b"{}", 0, 0)
        writer.finish()
    records = read_keys(path)
    assert records["a"].sequences == [0, 1, 3] and records["a"].log_ns == [100, 101, 103]
    assert records["b"].count == 1


def test_namespace_names_fit_the_kernel_limits() -> None:
    hosts = TwoHosts("srg123456789")
    assert len(hosts.robot_interface) <= 15 and len(hosts.operator_interface) <= 15
    assert hosts.robot_interface != hosts.operator_interface
    assert hosts.exec_prefix(hosts.robot) == ["ip", "netns", "exec", "srg123456789_robot"]


@pytest.mark.skipif(why_not_available() is not None, reason=str(why_not_available()))
def test_the_cable_cut_stops_traffic_and_the_namespaces_go_away() -> None:
    import subprocess
    import sys

    probe = "import socket,sys; s=socket.socket(); s.settimeout(1); sys.exit(s.connect_ex((sys.argv[1], 9)))"
    hosts = TwoHosts(f"srgc{__import__('os').getpid() % 10000}")
    with hosts:

        def run() -> int:
            argv = [*hosts.exec_prefix(hosts.operator), sys.executable, "-c", probe, hosts.robot_address]
            return subprocess.run(argv).returncode

        assert run() == 111  # refused: the robot host answered (nothing listens on port 9)
        hosts.link_down()
        assert run() != 111  # no answer with the cable cut
        hosts.link_up()
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert hosts.robot not in listed and hosts.operator not in listed
