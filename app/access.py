"""Who may call: with API keys set (``PLANNER_API_KEY``, one key or several separated by
commas), every request needs one in ``X-API-Key`` (or as ``Authorization: Bearer``, which
a Prometheus scraper can send) except the open ones: liveness and
readiness, the page and its assets, CORS preflights, and, unless ``PLANNER_DOCS_OPEN`` is
off, the API documentation. The check is the first thing the service's middleware does
with a request, so it comes before its body is read or validated, and a new route is
covered without saying so.

A request's caller is the key it came with, as a short digest (never the key itself):
jobs belong to it.
"""
from __future__ import annotations

import hashlib
import hmac

#: always open: liveness, readiness, the page and its assets
OPEN = ("/healthz", "/readyz", "/")
OPEN_PREFIXES = ("/static/",)
#: open with ``docs_open``: the documentation pages, their assets and the document
DOCS = ("/docs", "/redoc", "/openapi.json", "/docs/oauth2-redirect")
DOCS_PREFIXES = ("/static-offline-docs/",)


def caller_id(key: bytes) -> str:
    """A caller's name: a digest of its key."""
    return hashlib.sha256(b"gridplanner-caller:" + key).hexdigest()[:16]


class Access:
    """The keys, and which paths need none."""

    def __init__(self, api_key: str | None, docs_open: bool):
        self.keys = [k.strip().encode() for k in (api_key or "").split(",") if k.strip()]
        self.open = OPEN + (DOCS if docs_open else ())
        self.prefixes = OPEN_PREFIXES + (DOCS_PREFIXES if docs_open else ())

    @property
    def enabled(self) -> bool:
        return bool(self.keys)

    def is_open(self, method: str, path: str) -> bool:
        return method == "OPTIONS" or path in self.open or path.startswith(self.prefixes)

    def caller(self, given: bytes | None) -> str | None:
        """The caller of a request that came with the key ``given`` (compared in constant
        time with each key), or None when it is not one of them."""
        if given is None:
            return None
        found = None
        for key in self.keys:
            if hmac.compare_digest(given, key):
                found = key
        return None if found is None else caller_id(found)
