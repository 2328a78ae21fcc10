"""A real server's connection guards: one request's headers are bounded (413 and closed,
however slowly they come), and a client that never reads its answers loses its connection
after the write timeout (the answers' memory with it), while others are served."""
import socket
import time

import httpx
import numpy as np
import pytest

from tests.helpers.api import png
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("conn") / "data", warm_up="false",
                        max_header_bytes=16384, write_timeout_s=2) as (base, proc):
        yield base, int(base.rsplit(":", 1)[1])


def test_headers_past_their_bound_are_refused_and_closed(server):
    base, port = server
    with socket.create_connection(("127.0.0.1", port)) as s:
        s.sendall(b"GET /v1/algorithms HTTP/1.1\r\nHost: x\r\n")
        for _ in range(40):                       # 40 KB of one header, 1 KB at a time
            try:
                s.sendall(b"X-Junk: " + b"a" * 1016 + b"\r\n")
            except OSError:
                break
        s.settimeout(5)
        answer = b""
        try:
            while chunk := s.recv(65536):
                answer += chunk
        except OSError:
            pass
    assert answer.startswith(b"HTTP/1.1 413") and b"PAYLOAD_TOO_LARGE" in answer, answer[:200]
    assert httpx.get(base + "/v1/algorithms").status_code == 200   # others are served


def test_a_client_that_never_reads_is_dropped_after_the_write_timeout(server):
    base, port = server
    noise = (np.random.default_rng(0).random((1024, 1024)) * 255).astype(np.uint8)
    mid = httpx.post(base + "/v1/maps/upload", files={"map": ("n.png", png(noise))},
                     timeout=60).json()["map_id"]
    one = httpx.get(f"{base}/v1/maps/{mid}/image", timeout=30).content
    assert len(one) > 100_000
    with socket.create_connection(("127.0.0.1", port)) as s:
        request = f"GET /v1/maps/{mid}/image HTTP/1.1\r\nHost: x\r\n\r\n".encode()
        s.sendall(request * 200)                  # 200 answers of >0.1 MB, pipelined, unread
        time.sleep(5)                             # the write timeout is 2 s
        s.settimeout(5)                           # what the kernel still holds, then EOF
        got, closed = 0, False
        try:
            while chunk := s.recv(1 << 20):
                got += len(chunk)
            closed = True
        except ConnectionResetError:
            closed = True
        except OSError:
            pass
    assert closed and got < 200 * len(one), got
    assert httpx.get(base + "/healthz").status_code == 200
