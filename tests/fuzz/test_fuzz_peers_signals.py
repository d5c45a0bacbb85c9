"""Fuzz families of issue 23: non-dask peers at ``executor.address`` and signals at random times.

Peers (127.0.0.1 only): an HTTP server, a silent one, one that closes at once, one that sends
seeded random bytes, one that sends a dask frame header announcing a huge frame; each gives
one ``ConfigError`` line naming ``executor.address`` within the probe's timeout, and
allocates nothing from the peer's bytes. A real dask scheduler passes the same probe.
Signals: SIGINT to the process group of ``rsea-design run`` at seeded random times gives exit
130 and no traceback (the longer search over a whole study is
tests/test_untrusted_robust.py, marked slow).
"""

from __future__ import annotations

import os
import socket
import struct
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from rsea_design.errors import ConfigError
from rsea_design.executor import check_dask_address

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from test_untrusted_robust import (_stderr_without_importtime, _study_file,  # noqa: E402
                                   interrupt_at)

#: the probe's timeout in these tests [s] (the toolkit's default is 5 s)
TIMEOUT_S = 0.5


class Peer:
    """A TCP server on 127.0.0.1 that treats every connection with ``behave(conn)``."""

    def __init__(self, behave):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.behave = behave
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.closed = threading.Event()
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        self.sock.settimeout(0.1)
        while not self.closed.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            with conn:
                try:
                    self.behave(conn)
                except OSError:
                    pass

    def close(self):
        self.closed.set()
        self.sock.close()


def _silent(conn):
    time.sleep(3 * TIMEOUT_S)


def _close_at_once(conn):
    pass


def _http(conn):
    conn.settimeout(2.0)
    try:
        conn.recv(4096)
    except OSError:
        pass
    conn.sendall(b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\n\r\n")


def _http_first(conn):          # a server that speaks first, HTTP-looking
    conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")


def _huge_frame(conn):          # a dask-like header that announces 2^60 bytes
    conn.sendall(struct.pack("<QQQ", 2 ** 60, 1, 2 ** 60 - 16))
    time.sleep(TIMEOUT_S)


@pytest.mark.parametrize("behave, says", [
    (_silent, "sent nothing within"),
    (_close_at_once, "closed the connection"),
    (_http, "an HTTP server answered ('HTTP/1.1 404 Not Found'"),
    (_http_first, "an HTTP server answered ('HTTP/1.1 400 Bad Request')"),
    (_huge_frame, "not the frame header of a dask message"),
])
def test_non_dask_peers_are_one_line(behave, says):
    peer = Peer(behave)
    try:
        t0 = time.monotonic()
        with pytest.raises(ConfigError) as info:
            check_dask_address(peer.address, timeout_s=TIMEOUT_S)
        took = time.monotonic() - t0
    finally:
        peer.close()
    msg = str(info.value)
    assert msg.startswith(f"executor.address: {peer.address!r} is not a dask scheduler: ")
    assert says in msg and "\n" not in msg
    assert msg.endswith("expected a running dask scheduler, e.g. tcp://host:8786, or no "
                        "address for a local cluster")
    print(f"{behave.__name__}: refused in {took:.2f} s")


@pytest.mark.parametrize("seed", range(12))
def test_random_bytes_peers_are_one_line(seed):
    rng = np.random.default_rng(seed)
    payload = rng.integers(0, 256, size=int(rng.integers(1, 200)), dtype=np.uint8).tobytes()

    def behave(conn):
        conn.sendall(payload)
        time.sleep(TIMEOUT_S)

    peer = Peer(behave)
    try:
        with pytest.raises(ConfigError, match=r"^executor\.address: .* is not a dask scheduler: "):
            check_dask_address(peer.address, timeout_s=TIMEOUT_S)
    finally:
        peer.close()


@pytest.mark.parametrize("address", ["tcp://127.0.0.1", "127.0.0.1:notaport", "tcp://:8786",
                                     "tcp://127.0.0.1:70000"])
def test_malformed_addresses_are_one_line(address):
    with pytest.raises(ConfigError, match=r"^executor\.address: found .*expected tcp://HOST:PORT"):
        check_dask_address(address, timeout_s=TIMEOUT_S)


def test_a_closed_port_is_one_line():
    s = socket.create_server(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(ConfigError, match=r"^executor\.address: cannot connect to "):
        check_dask_address(f"tcp://127.0.0.1:{port}", timeout_s=TIMEOUT_S)


def test_a_dask_scheduler_passes_the_probe():
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=logging.ERROR) as cluster:
        check_dask_address(cluster.scheduler_address, timeout_s=5.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_sigint_at_a_random_time_exits_130_without_a_traceback(tmp_path, seed):
    delay = float(np.random.default_rng(seed).uniform(0.0, 1.5))
    study = _study_file(tmp_path)
    code, err, _ = interrupt_at(["run", str(study), "--out", str(tmp_path / "out"), "--quiet"],
                                delay)
    err = _stderr_without_importtime(err)
    assert "Traceback" not in err, err
    assert code in (130, None), (code, err)      # None: it ended before the signal
