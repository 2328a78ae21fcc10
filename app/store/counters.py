"""Counters of the map store (VDA 5050 header ids, one per robot's order topic): their
names and bounds, which both backends keep.

A counter is named by digests, so a client's string (a 10 MB ``serialNumber``) costs the
store 32 bytes; it belongs to a scope (the API key that uses it, so one key can neither
advance nor fill another's), lives until it has gone unused for :data:`COUNTER_TTL_S`
(then it starts over at 0) and a scope holds at most :data:`MAX_COUNTERS`.
"""
from __future__ import annotations

import hashlib

from ..errors import QuotaExceeded

#: a counter unused this long (seconds) is forgotten
COUNTER_TTL_S = 30 * 86400.0
#: counters one scope (API key) holds: a robot's order topic each
MAX_COUNTERS = 20_000


def _digest(text: str) -> str:
    return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


def counter_names(scope: str | None, key: str) -> tuple[str, str]:
    """The stored names (hex digests) of counter ``key`` of ``scope`` (None: no API
    keys)."""
    return _digest(scope or ""), _digest(key)


def counters_full() -> QuotaExceeded:
    return QuotaExceeded(f"this API key has {MAX_COUNTERS} VDA 5050 header counters (one "
                         "per robot's order topic) in use in the last "
                         f"{COUNTER_TTL_S / 86400:.0f} days, as many as it may",
                         {"max_counters": MAX_COUNTERS})
