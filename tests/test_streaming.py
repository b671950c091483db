"""Zenoh configuration guarantee and state streaming round trips, on loopback only.

Ports are picked free at run time; every session is closed when its test ends.
"""

from __future__ import annotations

import fnmatch
import json
import os
import socket
import threading
from pathlib import Path

import numpy as np
import pytest
from teleop_fixtures import free_port, loopback

from conductor.errors import ConfigError
from conductor.state import Schema, State
from conductor.streaming import DATA_HEADER, StateStreamer, StateSubscriber, StreamConfig, decode_state, encode_state
from conductor.zenoh_config import open_session, zenoh_config, zenoh_config_data
from conductor_platforms import mini_hubo

PLATFORM = mini_hubo.PLATFORM
KEY = "conductor/mini_hubo/state"


def _ipv4(hex_address: str) -> str:
    host, port = hex_address.split(":")
    return f"{socket.inet_ntoa(bytes.fromhex(host)[::-1])}:{int(port, 16)}"


def process_sockets() -> set[tuple[str, str, str]]:
    """(protocol, local, remote) of this process's internet sockets, from ``/proc``."""
    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = set()
    for proto in ("tcp", "tcp6", "udp", "udp6"):
        for line in Path(f"/proc/net/{proto}").read_text().splitlines()[1:]:
            cols = line.split()
            if cols[9] in inodes:
                v4 = proto in ("tcp", "udp")
                out.add((proto, _ipv4(cols[1]) if v4 else cols[1], _ipv4(cols[2]) if v4 else cols[2]))
    return out


@pytest.fixture
def schema() -> Schema:
    """Mini-Hubo's variables."""
    return Schema.for_platform(PLATFORM)


@pytest.fixture
def streamer_and_subscriber(schema):
    """A streamer listening on a free port and a subscriber connected to it; both closed afterwards."""
    port = free_port()
    streamer = StateStreamer(schema, StreamConfig(enabled=True, listen=[loopback(port)], rate=50.0,
                                                  include=["joint.*.pos", "ft.*", "zmp.*"]))
    subscriber = StateSubscriber(KEY, connect=[loopback(port)])
    yield streamer, subscriber
    subscriber.close()
    streamer.close()


def test_the_only_config_is_a_loopback_peer_without_multicast():
    listen, connect = [loopback(free_port())], [loopback(free_port())]
    data = zenoh_config_data(listen, connect)
    config = zenoh_config(listen, connect)
    assert json.loads(config.get_json("mode")) == "peer"
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    endpoints = json.loads(config.get_json("listen/endpoints")) + json.loads(config.get_json("connect/endpoints"))
    assert endpoints == listen + connect
    assert all(e.startswith("tcp/127.0.0.1:") for e in endpoints)
    assert data["scouting"] == {"multicast": {"enabled": False}}


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc to list the process's sockets")
def test_a_session_opens_only_loopback_tcp_sockets_and_closes_them():
    before = process_sockets()
    port = free_port()
    session = open_session([loopback(port)], [])
    opened = process_sockets() - before
    session.close()
    assert opened, "the session opened no socket"
    assert all(proto == "tcp" and local.startswith("127.0.0.1:") for proto, local, _ in opened), opened
    assert ("tcp", f"127.0.0.1:{port}", "0.0.0.0:0") in opened  # the listener, nothing on UDP (no scouting)
    assert not (process_sockets() - before), "sockets left open after close()"


@pytest.mark.parametrize("listen,connect,field", [
    (["tcp/0.0.0.0:7447"], [], r"stream\.listen\[0\]"),
    (["tcp/[::]:0"], [], r"stream\.listen\[0\]"),
    (["udp/127.0.0.1:7447"], [], r"stream\.listen\[0\]"),
    (["tcp/localhost:7447"], [], r"stream\.listen\[0\]"),
    (["tcp/127.0.0.1:7447"], ["tcp/192.168.1.2:7447"], r"stream\.connect\[0\]"),
    (["tcp/127.0.0.1:70000"], [], r"stream\.listen\[0\]: port 70000"),
    ([], ["tcp/127.0.0.1:0"], r"stream\.connect\[0\]: port 0"),
    ([], [], r"stream: give at least one"),
])
def test_non_loopback_endpoints_are_rejected_naming_the_field(listen, connect, field):
    with pytest.raises(ConfigError, match=f"^{field}"):
        zenoh_config_data(listen, connect, "stream")


def test_bad_key_and_include_are_rejected_before_any_socket(schema):
    config = StreamConfig(enabled=True, listen=[loopback(free_port())])
    with pytest.raises(ConfigError, match=r"^stream\.key: 'conductor/\*/state'"):
        StateStreamer(schema, StreamConfig(key="conductor/*/state", listen=config.listen))
    with pytest.raises(ConfigError, match=r"^stream\.include\[1\]: .*'nope\.\*'"):
        StateStreamer(schema, StreamConfig(include=["zmp.*", "nope.*"], listen=config.listen))


def test_round_trip_from_a_state_is_exact_and_throttled(schema, streamer_and_subscriber):
    streamer, subscriber = streamer_and_subscriber
    header = subscriber.fetch_header()
    assert header.names[0] == "time" and header.platform == "mini_hubo"
    patterns = ("joint.*.pos", "ft.*", "zmp.*")
    assert list(header.names[1:]) == [n for n in schema.names if any(fnmatch.fnmatchcase(n, p) for p in patterns)]
    assert header.units == tuple(schema.unit(n) for n in header.names)
    state, rng, sent = State(schema), np.random.default_rng(7), {}
    period = 1.0 / 200.0
    for tick in range(200):  # 1 s at 200 Hz, streamed at 50 Hz
        state.values[:] = rng.normal(size=len(schema))
        state.values[rng.integers(len(schema))] = np.nan
        state["time"] = tick * period
        before = streamer.published
        streamer.publish(tick, state)
        if streamer.published > before:
            sent[tick] = {n: state[n] for n in header.names}
    received = []
    while (message := subscriber.receive(timeout=1.0)) is not None:
        received.append(message)
    assert len(sent) == 50 and [m.tick for m in received] == sorted(sent)
    for message in received:
        expected = sent[message.tick]
        np.testing.assert_array_equal(message.values, [expected[n] for n in header.names])
        assert message.time == pytest.approx(message.tick * period)
    assert streamer.metrics()["errors"] == 0


def test_decoding_rejects_a_foreign_schema_or_a_truncated_message(schema, streamer_and_subscriber):
    streamer, _ = streamer_and_subscriber
    header = streamer.header
    payload = encode_state(header, 3, np.arange(len(header.names), dtype=float))
    assert len(payload) == DATA_HEADER.size + 8 * len(header.names)
    assert decode_state(header, payload).tick == 3
    with pytest.raises(ValueError, match="schema id"):
        decode_state(header, payload[:8] + bytes([payload[8] ^ 1]) + payload[9:])
    with pytest.raises(ValueError, match=f"for {len(header.names)} values"):
        decode_state(header, payload[:-8])


def test_subscriber_times_out_without_a_streamer():
    with StateSubscriber(KEY, listen=[loopback(free_port())]) as subscriber:
        assert subscriber.receive(timeout=0.2) is None
        with pytest.raises(TimeoutError, match=f"{KEY}/schema"):
            subscriber.fetch_header(timeout=0.3)


def test_a_run_streams_its_state_when_enabled(tmp_path):
    """``stream.enabled`` through the runtime: what arrives equals the Parquet log, tick for tick."""
    import pandas as pd

    from conductor.config import load_config
    from conductor.runtime import run

    root = Path(__file__).resolve().parents[1]
    port = free_port()
    with StateSubscriber(KEY, listen=[loopback(port)]) as subscriber:
        config = load_config(root / "configs" / "mini_hubo_mujoco.yaml", [
            "stream.enabled=true", "stream.listen=[]", f"stream.connect=['{loopback(port)}']",
            "loop.clock=wall", "script.duration=2.0", "record.rerun=false"])
        results = []
        runner = threading.Thread(target=lambda: results.append(run(config, root / "scripts" / "stand.py", tmp_path)))
        runner.start()
        subscriber.fetch_header(timeout=5.0)  # the schema is served while the run is live
        received = []
        while (message := subscriber.receive(timeout=1.0)) is not None:
            received.append(message)
        runner.join()
    (result,) = results
    assert result.ok and result.summary["stream"]["errors"] == 0
    log = pd.read_parquet(tmp_path / "log").set_index("tick")
    assert len(received) >= 40  # 50 Hz for 2 s; the first messages may precede the connection
    for message in received:
        row = log.loc[message.tick]
        for name in message.names:
            assert message[name] == pytest.approx(row[name], nan_ok=True), (message.tick, name)
