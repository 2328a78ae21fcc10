"""Pure-ASGI middleware: the request body limit (enforced while reading, with or without
Content-Length), request metrics, and a content security policy on the HTML pages."""
from __future__ import annotations

import json
import time

from .errors import STATUS, error_body
from .metrics import ServiceMetrics


async def send_error(send, code: str, message: str, details: dict | None = None) -> None:
    body = json.dumps(error_body(code, message, details)).encode()
    await send({"type": "http.response.start", "status": STATUS[code],
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})


class BodyLimit:
    """Read the whole body up to ``max_bytes`` before the app sees it; answer 413
    PAYLOAD_TOO_LARGE as soon as the declared or the received size passes the limit."""

    def __init__(self, app, max_bytes: int):
        self.app, self.max = app, max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        details = {"max_bytes": self.max}
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    declared = int(v)
                except ValueError:
                    return await send_error(send, "INVALID_REQUEST", "bad Content-Length", {})
                if declared > self.max:
                    return await send_error(send, "PAYLOAD_TOO_LARGE",
                                            "request body too large", details)
        chunks, total = [], 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            part = msg.get("body", b"")
            total += len(part)
            if total > self.max:
                return await send_error(send, "PAYLOAD_TOO_LARGE", "request body too large",
                                        details)
            chunks.append(part)
            if not msg.get("more_body", False):
                break
        body = b"".join(chunks)
        delivered = False

        async def replay():
            nonlocal delivered
            if not delivered:
                delivered = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


class RequestMetrics:
    """Count requests and time them, labelled by route template (not raw path)."""

    def __init__(self, app, metrics: ServiceMetrics):
        self.app, self.metrics = app, metrics

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        t0 = time.perf_counter()
        status = [500]

        async def capture(msg):
            if msg["type"] == "http.response.start":
                status[0] = msg["status"]
            await send(msg)

        try:
            await self.app(scope, receive, capture)
        finally:
            route = scope.get("route")
            label = getattr(route, "path", "unmatched")
            self.metrics.requests.labels(scope["method"], label, str(status[0])).inc()
            self.metrics.latency.labels(scope["method"], label).observe(
                time.perf_counter() - t0)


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
