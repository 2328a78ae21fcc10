"""``planner serve``: uvicorn (uvloop, httptools) with the service's connection guards.

uvicorn closes an idle keep-alive connection after ``keep_alive_s``, but not a connection
that never sends a request, nor one that sends its headers a byte at a time; and it accepts
connections until the process runs out of file descriptors, and then logs every failed
accept. :class:`GuardedProtocol` adds what is missing:

- a header timeout: a connection has ``header_timeout_s`` from connecting (or from the
  first byte of its next request) to the end of the request's headers, else it is closed;
- a header size: past ``max_header_bytes`` of one request's headers, 413 and closed (so
  unfinished headers hold at most that times ``max_connections``);
- a write timeout: an answer whose client does not read it (the transport's buffer full)
  for ``write_timeout_s`` drops the connection, and with it what the answer held;
- a connection limit: past ``max_connections`` the oldest connection without a request in
  progress is closed to make room, and when every one is busy the new one gets 503
  OVERLOADED and is closed — so a flood of idle sockets cannot lock out ``/healthz``;
- error bodies: a request the HTTP parser rejects gets the service's JSON error body
  (400 INVALID_REQUEST) instead of uvicorn's plain text;
- a liveness fast path: ``GET /healthz`` is answered (``{"status": "ok"}``, then the
  connection is closed) as soon as its headers are parsed, without a task of its own, so
  it waits for one turn of the event loop rather than for every request in flight.

The process also raises its file-descriptor limit to the hard limit, and repeated log
records (accept errors under a flood) are rate-limited to one a second per message.
"""
from __future__ import annotations

import copy
import functools
import json
import logging
import resource
import socket
import time

import uvicorn
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from .errors import error_body
from .settings import Settings


HEALTHY = b'{"status":"ok"}'


def _bytes_waiting(transport) -> bool:
    """Bytes a client sent that the event loop has not read yet (peeked, not taken)."""
    sock = transport.get_extra_info("socket")
    if sock is None:
        return False
    peek = socket.socket(fileno=sock.fileno())
    try:
        return bool(peek.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT))
    except OSError:                  # nothing waiting (EAGAIN), or the socket is gone
        return False
    finally:
        peek.detach()


class GuardedProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol with a header timeout and a connection limit (both from
    the settings, read once in each worker process: :func:`limits`)."""

    def connection_made(self, transport) -> None:  # type: ignore[override]
        (self.header_timeout_s, self.max_connections, self.max_header_bytes,
         self.write_timeout_s) = limits()
        super().connection_made(transport)
        self.opened_at = time.monotonic()
        self.header_timer = self.write_timer = None
        self.header_bytes = 0
        if len(self.connections) > self.max_connections and not self._make_room():
            self._refuse()
            return
        self._arm()

    def data_received(self, data: bytes) -> None:
        if self.header_timer is None and self.idle():
            self._arm()                  # the first bytes of a new request
            self.header_bytes = 0
        super().data_received(data)
        if self.header_timer is not None:            # the headers are not complete yet
            self.header_bytes += len(data)
            if self.header_bytes > self.max_header_bytes:
                self._respond(413, "PAYLOAD_TOO_LARGE", "request headers too large",
                              {"max_header_bytes": self.max_header_bytes})

    def pause_writing(self) -> None:
        super().pause_writing()
        if self.write_timer is None:
            self.write_timer = self.loop.call_later(self.write_timeout_s, self.transport.abort)

    def resume_writing(self) -> None:
        super().resume_writing()
        if self.write_timer is not None:
            self.write_timer.cancel()
            self.write_timer = None

    def on_headers_complete(self) -> None:
        self._disarm()
        if self.url == b"/healthz" and self.parser.get_method() in (b"GET", b"HEAD"):
            self._respond(200, None, "", {})
            return
        super().on_headers_complete()

    # a request answered here (the liveness probe) has no cycle: the parser's callbacks
    # for the rest of its message are no-ops (uvicorn's would fail, logged as an invalid
    # request on every probe)
    def on_body(self, body: bytes) -> None:
        if self.cycle is not None:
            super().on_body(body)

    def on_message_complete(self) -> None:
        if self.cycle is not None:
            super().on_message_complete()

    def connection_lost(self, exc) -> None:
        self._disarm()
        if self.write_timer is not None:
            self.write_timer.cancel()
            self.write_timer = None
        super().connection_lost(exc)

    def idle(self) -> bool:
        """No request in progress (none yet, or the last one answered)."""
        return self.cycle is None or self.cycle.response_complete

    def _arm(self) -> None:
        self._disarm()
        self.header_timer = self.loop.call_later(self.header_timeout_s, self._expire)

    def _disarm(self) -> None:
        if getattr(self, "header_timer", None) is not None:
            self.header_timer.cancel()
            self.header_timer = None

    def _expire(self) -> None:
        self.header_timer = None
        if not self.transport.is_closing():
            self.transport.close()

    def _make_room(self) -> bool:
        """Close the oldest idle connection other than this one; False when none is. A
        connection whose request has arrived but is not read yet (a probe, while the loop
        accepts a flood) is not idle."""
        idle = sorted((c for c in self.connections if c is not self
                       and isinstance(c, GuardedProtocol) and c.idle()
                       and not c.transport.is_closing()), key=lambda c: c.opened_at)
        for c in idle:
            if not _bytes_waiting(c.transport):
                c.transport.close()
                return True
        return False

    def _refuse(self) -> None:
        self._respond(503, "OVERLOADED", "too many open connections; retry shortly",
                      {"max_connections": self.max_connections}, b"retry-after: 1\r\n")

    def send_400_response(self, msg: str) -> None:
        self._respond(400, "INVALID_REQUEST", f"not a valid HTTP request: {msg}", {})

    def _respond(self, status: int, code: str | None, message: str, details: dict,
                 extra: bytes = b"") -> None:
        """Answer and close: an error body, or (no code) the liveness answer."""
        body = HEALTHY if code is None else json.dumps(error_body(code, message, details)).encode()
        reason = {200: b"OK", 400: b"Bad Request", 413: b"Content Too Large",
                  503: b"Service Unavailable"}[status]
        self.transport.write(b"HTTP/1.1 %d %s\r\ncontent-type: application/json\r\n"
                             b"content-length: %d\r\nconnection: close\r\n%s\r\n%s"
                             % (status, reason, len(body), extra, body))
        self.transport.close()


class RateLimit(logging.Filter):
    """Let each distinct message through at most once a second, counting the others."""

    def __init__(self):
        super().__init__()
        self.last: dict[str, float] = {}
        self.suppressed: dict[str, int] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        key = str(record.msg)[:200]
        now = time.monotonic()
        if now - self.last.get(key, -1e9) < 1.0:
            self.suppressed[key] = self.suppressed.get(key, 0) + 1
            return False
        self.last[key] = now
        n = self.suppressed.pop(key, 0)
        if n:
            record.msg = f"{record.msg} (and {n} more like it in the last second)"
        return True


def raise_fd_limit() -> int:
    """Raise the soft limit on open files to the hard limit; returns the new limit."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < hard:
        resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    return hard


@functools.cache
def limits() -> tuple[float, int, int, float]:
    """This process's header timeout (s), connection limit, header bytes and write timeout
    (s), from its settings; the file limit is raised first and the connection limit kept
    under it."""
    s = Settings()
    return (s.header_timeout_s, min(s.max_connections, max(8, raise_fd_limit() - 64)),
            s.max_header_bytes, s.write_timeout_s)


def log_config(s: Settings) -> dict:
    """uvicorn's logging configuration (applied in every worker) plus the service's: the
    ``planner`` logger on stderr, and the access log (one JSON line per request, from
    :mod:`app.middleware`) on stdout unless ``access_log`` is off. uvicorn's own access
    log stays off: ours has the request id, the route and the error code."""
    cfg = copy.deepcopy(uvicorn.config.LOGGING_CONFIG)
    cfg["formatters"]["line"] = {"format": "%(message)s"}
    cfg["handlers"]["planner"] = {"class": "logging.StreamHandler", "formatter": "default",
                                  "stream": "ext://sys.stderr"}
    cfg["handlers"]["planner_access"] = {"class": "logging.StreamHandler",
                                         "formatter": "line", "stream": "ext://sys.stdout"}
    cfg["loggers"]["planner"] = {"handlers": ["planner"], "level": "INFO", "propagate": False}
    cfg["loggers"]["planner.access"] = {"handlers": ["planner_access"], "propagate": False,
                                        "level": "INFO" if s.access_log else "WARNING"}
    cfg["filters"] = {"rate_limit": {"()": RateLimit}}
    for name in ("asyncio", "uvicorn.error"):
        cfg["loggers"].setdefault(name, {})["filters"] = ["rate_limit"]
    return cfg


def serve(host: str | None = None, port: int | None = None, workers: int | None = None) -> int:
    s = Settings()
    uvicorn.run("app.main:create_app", factory=True, host=host or s.host, port=port or s.port,
                workers=workers or s.workers, proxy_headers=True, timeout_graceful_shutdown=30,
                timeout_keep_alive=s.keep_alive_s, http="app.server:GuardedProtocol",
                log_config=log_config(s), log_level="info", access_log=False)
    return 0
