"""The clients: every endpoint is one method of :class:`.endpoints.Endpoints`, which builds the
request; :class:`PlannerClient` sends it with ``httpx.Client``, :class:`AsyncPlannerClient`
with ``httpx.AsyncClient`` (its methods are coroutines)."""
from __future__ import annotations

import asyncio
import json
import time
from typing import Any, Iterator

import httpx

from .endpoints import Call, Endpoints
from .types import Job, MapInfo


class PlannerError(Exception):
    """A non-2xx answer: ``code`` (the service's error code), ``details``, ``status`` (HTTP)
    and ``request_id``."""

    def __init__(self, status: int, code: str, message: str, details: dict[str, Any],
                 request_id: str | None):
        super().__init__(f"{code}: {message}")
        self.status, self.code, self.message = status, code, message
        self.details, self.request_id = details, request_id


def _error(r: httpx.Response) -> PlannerError:
    try:
        e = r.json()["error"]
        return PlannerError(r.status_code, e["code"], e["message"], e.get("details", {}),
                            e.get("request_id") or r.headers.get("x-request-id"))
    except (ValueError, KeyError, TypeError):
        return PlannerError(r.status_code, f"HTTP_{r.status_code}", r.text[:200], {},
                            r.headers.get("x-request-id"))


def _answer(r: httpx.Response, call: Call):
    if r.status_code >= 400:
        raise _error(r)
    if call.answer == "json":
        return r.json()
    if call.answer == "bytes":
        return r.content
    if call.answer == "text":
        return r.text
    if call.answer == "events":
        return server_events(r.text)
    return None


def server_events(text: str) -> list[dict[str, Any]]:
    """Server-Sent Events as ``{"event", "data", "id"}`` (``data`` parsed as JSON; ``id``
    None when the event has none), comments left out."""
    out = []
    for block in text.split("\n\n"):
        event, data, eid = "message", [], None
        for line in block.split("\n"):
            if line.startswith("event:"):
                event = line[6:].strip()
            elif line.startswith("data:"):
                data.append(line[5:].strip())
            elif line.startswith("id:"):
                eid = line[3:].strip()
        if data:
            out.append({"event": event, "data": json.loads("\n".join(data)), "id": eid})
    return out


def _retry_after(r: httpx.Response, attempt: int, retries: int, cap: float) -> float | None:
    """Seconds to wait before retrying a 503, or None to give up."""
    if r.status_code != 503 or attempt >= retries:
        return None
    try:
        return min(cap, float(r.headers.get("retry-after", "1")))
    except ValueError:
        return min(cap, 1.0)


def _kwargs(call: Call) -> dict[str, Any]:
    return {k: v for k, v in (("json", call.json), ("params", call.params),
                              ("files", call.files), ("data", call.data),
                              ("headers", call.headers or None)) if v is not None}


def _http(base_url: str, api_key: str | None, timeout: float) -> dict[str, Any]:
    """The settings of either client's httpx client (the key as ``X-API-Key``)."""
    return {"base_url": base_url, "timeout": timeout,
            "headers": {"X-API-Key": api_key} if api_key else {}}


class PlannerClient(Endpoints):
    """The synchronous client. ``api_key`` is sent as ``X-API-Key`` (map writes);
    ``retries``: how many times a 503 is retried after its ``Retry-After`` (at most
    ``max_wait`` seconds each)."""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", *, api_key: str | None = None,
                 timeout: float = 60.0, retries: int = 3, max_wait: float = 30.0,
                 transport: httpx.BaseTransport | None = None):
        self._http = httpx.Client(**_http(base_url, api_key, timeout), transport=transport)
        self.retries, self.max_wait = retries, max_wait

    def _send(self, call: Call):
        attempt = 0
        while True:
            r = self._http.request(call.method, call.path, **_kwargs(call))
            wait = _retry_after(r, attempt, self.retries, self.max_wait)
            if wait is None:
                return _answer(r, call)
            time.sleep(wait)
            attempt += 1

    def wait_job(self, job_id: str, *, timeout: float = 600.0, poll: float = 0.2) -> Job:
        """Poll a job until it is done, failed or cancelled."""
        end = time.monotonic() + timeout
        while True:
            job = self.get_job(job_id)
            if job["status"] in ("done", "failed", "cancelled") or time.monotonic() > end:
                return job
            time.sleep(poll)

    def iter_maps(self, limit: int = 100) -> Iterator[MapInfo]:
        """Every map, following the pages."""
        cursor = None
        while True:
            page = self.list_maps(cursor=cursor, limit=limit)
            yield from page["maps"]
            cursor = page["next_cursor"]
            if cursor is None:
                return

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> "PlannerClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class AsyncPlannerClient(Endpoints):
    """The asyncio client: the same methods, as coroutines."""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", *, api_key: str | None = None,
                 timeout: float = 60.0, retries: int = 3, max_wait: float = 30.0,
                 transport: httpx.AsyncBaseTransport | None = None):
        self._http = httpx.AsyncClient(**_http(base_url, api_key, timeout),
                                       transport=transport)
        self.retries, self.max_wait = retries, max_wait

    async def _send(self, call: Call):
        attempt = 0
        while True:
            r = await self._http.request(call.method, call.path, **_kwargs(call))
            wait = _retry_after(r, attempt, self.retries, self.max_wait)
            if wait is None:
                return _answer(r, call)
            await asyncio.sleep(wait)
            attempt += 1

    async def wait_job(self, job_id: str, *, timeout: float = 600.0,
                       poll: float = 0.2) -> Job:
        end = time.monotonic() + timeout
        while True:
            job = await self.get_job(job_id)
            if job["status"] in ("done", "failed", "cancelled") or time.monotonic() > end:
                return job
            await asyncio.sleep(poll)

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> "AsyncPlannerClient":
        return self

    async def __aexit__(self, *exc) -> None:
        await self.aclose()
