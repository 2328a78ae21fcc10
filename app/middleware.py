"""Pure-ASGI middleware, outermost first: :class:`NeverRaise` (no exception leaves the app),
:class:`RequestLog` (request id, trace context, metrics, the access log), :class:`BodyLimit`
(the body read in full, bounded in size, time and memory, before the app sees it) and
:class:`PagePolicy` (a content security policy on the HTML pages)."""
from __future__ import annotations

import asyncio
import logging
import re
import threading
import time
import uuid

import orjson

from .errors import STATUS, Overloaded, PayloadTooLarge, RequestTimeout, error_body
from .metrics import ServiceMetrics

log = logging.getLogger("planner")
access = logging.getLogger("planner.access")
REQUEST_ID = re.compile(rb"^[A-Za-z0-9._:-]{1,128}$")
TRACEPARENT = re.compile(rb"^[0-9a-f]{2}-[0-9a-f]{32}-[0-9a-f]{16}-[0-9a-f]{2}$")


def request_id(scope) -> str | None:
    return scope.get("state", {}).get("request_id")


async def send_error(send, scope, code: str, message: str, details: dict | None = None,
                     headers: tuple = ()) -> None:
    """An error answer that also closes the connection (the request was not read to its
    end, or the server is in doubt about it)."""
    body = orjson.dumps(error_body(code, message, details, request_id(scope)))
    await send({"type": "http.response.start", "status": STATUS[code],
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close"), *headers]})
    await send({"type": "http.response.body", "body": body})


class NeverRaise:
    """The last line: an exception that escapes the app is logged and answered with 500
    INTERNAL (if no answer has started) and ``Connection: close``, and never re-raised, so
    the server keeps the connection's state straight and the client's next request, on a
    new connection, works. No input should get here; tests check that none does."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        started = False

        async def watch(msg):
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, receive, watch)
        except Exception as e:
            log.exception("unhandled error on %s", scope.get("path", "")[:200])
            if not started:
                await send_error(send, scope, "INTERNAL", "internal error",
                                 {"type": type(e).__name__})


class BodyLimit:
    """Read the whole body before the app sees it, within three bounds: ``max_bytes`` per
    request (413 PAYLOAD_TOO_LARGE, as soon as the declared or received size passes it),
    ``timeout_s`` to receive it (408 REQUEST_TIMEOUT) and ``max_buffered`` bytes held over
    all requests at once (503 OVERLOADED). Each answers at once and closes the connection."""

    def __init__(self, app, max_bytes: int, timeout_s: float, max_buffered: int):
        self.app, self.max, self.timeout, self.max_buffered = app, max_bytes, timeout_s, max_buffered
        self.buffered = 0
        self._lock = threading.Lock()

    def _hold(self, n: int) -> bool:
        with self._lock:
            if self.buffered + n > self.max_buffered:
                return False
            self.buffered += n
            return True

    def _release(self, n: int) -> None:
        with self._lock:
            self.buffered -= n

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        details = {"max_bytes": self.max}
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    declared = int(v)
                except ValueError:
                    return await send_error(send, scope, "INVALID_REQUEST", "bad Content-Length", {})
                if declared > self.max:
                    return await send_error(send, scope, PayloadTooLarge.code,
                                            "request body too large", details)
        chunks, total = [], 0
        end = asyncio.get_running_loop().time() + self.timeout
        try:
            while True:
                try:
                    async with asyncio.timeout_at(end):
                        msg = await receive()
                except TimeoutError:
                    return await send_error(send, scope, RequestTimeout.code,
                                            f"the request body did not arrive within "
                                            f"{self.timeout:g} s", {"received_bytes": total})
                if msg["type"] == "http.disconnect":
                    return
                part = msg.get("body", b"")
                if total + len(part) > self.max:
                    return await send_error(send, scope, PayloadTooLarge.code,
                                            "request body too large", details)
                if part and not self._hold(len(part)):
                    return await send_error(
                        send, scope, Overloaded.code, "the server holds too many request bodies; "
                        "retry shortly", {"max_buffered_bytes": self.max_buffered},
                        ((b"retry-after", b"1"),))
                total += len(part)
                chunks.append(part)
                if not msg.get("more_body", False):
                    break
            body = b"".join(chunks)
            chunks.clear()
            delivered = False

            async def replay():
                nonlocal delivered
                if not delivered:
                    delivered = True
                    return {"type": "http.request", "body": body, "more_body": False}
                return await receive()

            await self.app(scope, replay, send)
        finally:
            self._release(total)


class RequestLog:
    """Per request: its id (``X-Request-ID`` echoed when the client sent a valid one, else
    made here) and the W3C ``traceparent`` passed through, both on the answer and in the
    request's state (error bodies carry the id); the request metrics, labelled by route
    template; and one JSON line on the ``planner.access`` logger."""

    def __init__(self, app, metrics: ServiceMetrics):
        self.app, self.metrics = app, metrics

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        t0 = time.perf_counter()
        rid = trace = None
        for k, v in scope.get("headers", ()):
            if k == b"x-request-id" and REQUEST_ID.match(v):
                rid = v.decode()
            elif k == b"traceparent" and TRACEPARENT.match(v):
                trace = v
        rid = rid or uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = rid
        extra = [(b"x-request-id", rid.encode())]
        if trace is not None:
            extra.append((b"traceparent", trace))
        status = [500]

        async def tagged(msg):
            if msg["type"] == "http.response.start":
                status[0] = msg["status"]
                msg["headers"] = [*msg.get("headers", ()), *extra]
            await send(msg)

        try:
            await self.app(scope, receive, tagged)
        finally:
            seconds = time.perf_counter() - t0
            route = getattr(scope.get("route"), "path", "unmatched")
            m = self.metrics
            m.requests.labels(scope["method"], route, str(status[0])).inc()
            m.latency.labels(scope["method"], route).observe(seconds)
            code = scope["state"].get("error_code")
            if status[0] >= 422:
                m.answered(route, status[0], code)
            if access.isEnabledFor(logging.INFO):
                access.info(orjson.dumps({
                    "ts": time.time(), "request_id": rid, "method": scope["method"],
                    "path": scope.get("path", "")[:200], "route": route, "status": status[0],
                    "code": code, "duration_ms": round(seconds * 1000.0, 3),
                    "client": (scope.get("client") or ("",))[0],
                    "traceparent": trace.decode() if trace else None}).decode())


#: the pages (/, /docs, /redoc) load everything from this service and nothing from outside:
#: sites are often air-gapped, and a page of a robot fleet's planner has no business
#: calling third parties (ReDoc, for one, asks a CDN for its logo; this blocks it)
CSP = (b"default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' "
       b"'unsafe-inline'; img-src 'self' data: blob:; worker-src 'self' blob:; "
       b"connect-src 'self'; font-src 'self' data:; frame-ancestors 'self'")


class PagePolicy:
    """Add ``Content-Security-Policy`` to HTML answers."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def with_policy(msg):
            if msg["type"] == "http.response.start" and any(
                    k == b"content-type" and v.startswith(b"text/html")
                    for k, v in msg.get("headers", ())):
                msg["headers"] = [*msg["headers"], (b"content-security-policy", CSP)]
            await send(msg)

        await self.app(scope, receive, with_policy)
