"""The service's one pure-ASGI middleware, :class:`ServiceMiddleware`. For every request it

- checks its API key first (:mod:`.access`), before anything of its body is read: 401
  UNAUTHORIZED when the service has keys and the path is not open; the caller goes into
  the request's state;
- gives it an id (``X-Request-ID`` echoed when the client sent a valid one, else made here)
  and passes the W3C ``traceparent`` through; both go on the answer, and the id into the
  request's state, from where error bodies take it;
- reads the whole body before the app sees it, within three bounds: ``max_bytes`` per
  request (413 PAYLOAD_TOO_LARGE, as soon as the declared or received size passes it),
  ``body_timeout_s`` to receive it (408 REQUEST_TIMEOUT) and ``max_buffered`` bytes held
  over all requests at once (503 OVERLOADED); each of these answers at once and closes the
  connection;
- adds a content security policy to HTML answers (the pages load nothing from outside);
- is the last line against exceptions: one that escapes the app is logged and answered
  with 500 INTERNAL (if no answer has started) and ``Connection: close``, and not
  re-raised, so the server keeps the connection straight (no input should get here; tests
  check that none does);
- counts and times the request (labelled by route template) and writes one JSON line on
  the ``planner.access`` logger (method, path, route, status, code, duration, bytes sent,
  client address, request id; ``planner serve`` prints it on stdout).

One layer rather than five, because each ASGI layer costs a call per message.
"""
from __future__ import annotations

import asyncio
import itertools
import logging
import os
import re
import threading
import time

import orjson

from .access import Access
from .errors import STATUS, Overloaded, PayloadTooLarge, RequestTimeout, error_body
from .metrics import ServiceMetrics

log = logging.getLogger("planner")
access = logging.getLogger("planner.access")
REQUEST_ID = re.compile(rb"^[A-Za-z0-9._:-]{1,128}$")
TRACEPARENT = re.compile(rb"^[0-9a-f]{2}-[0-9a-f]{32}-[0-9a-f]{16}-[0-9a-f]{2}$")
#: made request ids: a random tag of this process and a counter (unique across replicas)
_TAG = os.urandom(6).hex()
_COUNT = itertools.count(1)
#: the pages (/, /docs, /redoc) load everything from this service and nothing from outside:
#: sites are often air-gapped, and a page of a robot fleet's planner has no business
#: calling third parties (ReDoc, for one, asks a CDN for its logo; this blocks it)
CSP = (b"default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' "
       b"'unsafe-inline'; img-src 'self' data: blob:; worker-src 'self' blob:; "
       b"connect-src 'self'; font-src 'self' data:; frame-ancestors 'self'")


def request_id(scope) -> str | None:
    return scope.get("state", {}).get("request_id")


async def send_error(send, scope, code: str, message: str, details: dict | None = None,
                     headers: tuple = ()) -> None:
    """An error answer that also closes the connection (the request was not read to its
    end, or the server is in doubt about it)."""
    body = orjson.dumps(error_body(code, message, details, request_id(scope)))
    scope.setdefault("state", {})["error_code"] = code          # for the access log
    await send({"type": "http.response.start", "status": STATUS[code],
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close"), *headers]})
    await send({"type": "http.response.body", "body": body})


class ServiceMiddleware:
    def __init__(self, app, metrics: ServiceMetrics, access: Access, max_bytes: int,
                 body_timeout_s: float, max_buffered: int):
        self.app, self.metrics, self.access = app, metrics, access
        self.max, self.timeout, self.max_buffered = max_bytes, body_timeout_s, max_buffered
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
        t0 = time.perf_counter()
        rid = trace = length = key = None
        for k, v in scope.get("headers", ()):
            if k == b"x-request-id" and REQUEST_ID.match(v):
                rid = v.decode()
            elif k == b"traceparent" and TRACEPARENT.match(v):
                trace = v
            elif k == b"content-length":
                length = v
            elif k == b"x-api-key":
                key = v
            elif k == b"authorization" and v[:7].lower() == b"bearer " and key is None:
                key = v[7:].strip()              # what a Prometheus scraper can send
        rid = rid or f"{_TAG}-{next(_COUNT):x}"
        state = scope.setdefault("state", {})
        state["request_id"] = rid
        extra = [(b"x-request-id", rid.encode())]
        if trace is not None:
            extra.append((b"traceparent", trace))
        status, held, sent = 0, [0], 0

        async def tagged(msg):
            nonlocal status, sent
            if msg["type"] == "http.response.body":
                sent += len(msg.get("body", b""))
            elif msg["type"] == "http.response.start":
                status = msg["status"]
                headers = [*msg.get("headers", ()), *extra]
                if any(k == b"content-type" and v.startswith(b"text/html") for k, v in headers):
                    headers.append((b"content-security-policy", CSP))
                msg["headers"] = headers
            await send(msg)

        try:
            if self.access.enabled:
                state["caller"] = self.access.caller(key)
                if state["caller"] is None and not self.access.is_open(scope["method"],
                                                                        scope["path"]):
                    await send_error(tagged, scope, "UNAUTHORIZED", "missing or wrong "
                                     "X-API-Key", {})
                    return
            body = await self._read(scope, receive, tagged, length, held)
            if body is not None:
                delivered = False

                async def replay():
                    nonlocal delivered
                    if not delivered:
                        delivered = True
                        return {"type": "http.request", "body": body, "more_body": False}
                    return await receive()

                await self.app(scope, replay, tagged)
        except Exception as e:
            log.exception("unhandled error on %s", scope.get("path", "")[:200])
            state["error_code"] = "INTERNAL"
            if not status:
                await send_error(tagged, scope, "INTERNAL", "internal error",
                                 {"type": type(e).__name__})
        finally:
            self._release(held[0])
            self._account(scope, status or 500, trace, time.perf_counter() - t0, sent)

    async def _read(self, scope, receive, send, length: bytes | None, held: list[int]):
        """The body, or None after answering an error; ``held[0]`` counts the bytes held
        towards ``max_buffered`` (the caller releases them)."""
        details = {"max_bytes": self.max}
        if length is not None:
            try:
                declared = int(length)
            except ValueError:
                await send_error(send, scope, "INVALID_REQUEST", "bad Content-Length", {})
                return None
            if declared > self.max:
                await send_error(send, scope, PayloadTooLarge.code, "request body too large",
                                 details)
                return None
        chunks, total = [], 0
        end = asyncio.get_running_loop().time() + self.timeout
        while True:
            try:
                async with asyncio.timeout_at(end):
                    msg = await receive()
            except TimeoutError:
                await send_error(send, scope, RequestTimeout.code, "the request body did not "
                                 f"arrive within {self.timeout:g} s", {"received_bytes": total})
                return None
            if msg["type"] == "http.disconnect":
                return None
            part = msg.get("body", b"")
            if total + len(part) > self.max:
                await send_error(send, scope, PayloadTooLarge.code, "request body too large",
                                 details)
                return None
            if part and not self._hold(len(part)):
                await send_error(send, scope, Overloaded.code, "the server holds too many "
                                 "request bodies; retry shortly",
                                 {"max_buffered_bytes": self.max_buffered},
                                 ((b"retry-after", b"1"),))
                return None
            held[0] += len(part)
            total += len(part)
            chunks.append(part)
            if not msg.get("more_body", False):
                return chunks[0] if len(chunks) == 1 else b"".join(chunks)

    def _account(self, scope, status: int, trace, seconds: float, sent: int) -> None:
        route = getattr(scope.get("route"), "path", "unmatched")
        m = self.metrics
        m.requests.labels(scope["method"], route, str(status)).inc()
        m.latency.labels(scope["method"], route).observe(seconds)
        state = scope["state"]
        code = state.get("error_code")
        if status >= 422:
            m.answered(route, status, code)
        if access.isEnabledFor(logging.INFO):
            access.info(orjson.dumps({
                "ts": round(time.time(), 6), "request_id": state["request_id"],
                "method": scope["method"], "path": scope.get("path", "")[:200],
                "route": route, "status": status, "code": code,
                "duration_ms": round(seconds * 1000.0, 3), "bytes": sent,
                "client": (scope.get("client") or ("",))[0],
                "traceparent": trace.decode() if trace else None}).decode())
