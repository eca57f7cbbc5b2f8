"""``synth sweep --scheduler``: bad addresses and peers that are not Dask schedulers are one
line and exit 2 (issue 26): an empty address, another protocol, a port out of range, a closed
port, a silent peer (an HTTP server waits for a request), a peer sending other bytes."""

from __future__ import annotations

import socket
import threading

import pytest

from synth.errors import SynthError
from synth.sweep.engine import parse_scheduler, probe_scheduler


@pytest.mark.parametrize("address,words", [
    ("", "an empty address"), ("   ", "an empty address"),
    ("tls://1.2.3.4:8786", "tls:// protocol is not supported"),
    ("ucx://host:1", "ucx:// protocol is not supported"),
    ("tcp://127.0.0.1:99999", "port from 1 to 65535"), ("tcp://host", "tcp://HOST:PORT"),
    ("tcp://:80", "tcp://HOST:PORT"),
])
def test_bad_addresses(address, words) -> None:
    with pytest.raises(SynthError, match=words):
        parse_scheduler(address)


def test_good_addresses() -> None:
    assert parse_scheduler("tcp://127.0.0.1:8786") == ("127.0.0.1", 8786)
    assert parse_scheduler("localhost:8786") == ("localhost", 8786)
    assert parse_scheduler("tcp://[::1]:8786") == ("::1", 8786)


def _server(greeting: bytes | None):
    """A local peer that sends ``greeting`` on every connection (None: sends nothing)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    stop = threading.Event()

    def serve() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except TimeoutError:
                continue
            if greeting is not None:
                conn.sendall(greeting)
            stop.wait(2)
            conn.close()

    threading.Thread(target=serve, daemon=True).start()
    return srv.getsockname()[1], stop


def test_a_silent_peer_and_a_foreign_one_are_refused_quickly() -> None:
    port, stop = _server(None)
    try:
        with pytest.raises(SynthError, match="no Dask scheduler answers"):
            probe_scheduler(f"tcp://127.0.0.1:{port}", seconds=0.5)
    finally:
        stop.set()
    port, stop = _server(b"\xff" * 64)  # its "length" would be 2^64 - 1 bytes
    try:
        with pytest.raises(SynthError, match="does not speak Dask's protocol"):
            probe_scheduler(f"tcp://127.0.0.1:{port}", seconds=2)
    finally:
        stop.set()
    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))
    free_port = closed.getsockname()[1]
    closed.close()
    with pytest.raises(SynthError, match="cannot connect"):
        probe_scheduler(f"tcp://127.0.0.1:{free_port}", seconds=1)


def test_a_dask_like_greeting_passes_the_probe() -> None:
    head = (58).to_bytes(8, "little") + (1).to_bytes(8, "little") + b"\0" * 48
    port, stop = _server(head)
    try:
        probe_scheduler(f"tcp://127.0.0.1:{port}", seconds=2)
    finally:
        stop.set()
