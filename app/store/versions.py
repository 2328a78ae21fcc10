"""Named maps: numbered, immutable versions committed with compare-and-set, keep-out zones
applied on top, pins that keep a version from being pruned, and pruning past ``keep``
versions or ``max_age_s`` (then the contents no version uses are dropped). The part of
:class:`.maps.MapStore` that writes names; it relies on the store's contents and reads."""
from __future__ import annotations

import random
import threading
import time
from contextlib import contextmanager

from planner_core import Grid
from planner_core.edits import apply_operations, parse_operations
from planner_core.errors import InvalidRequest

from ..errors import MapVersionConflict, ReadOnlyMap, StoreUnavailable, UnknownMap
from .files import CONTENT_ID, NAME
from .records import describe, epoch, now_stamp, with_zones

#: compare-and-set attempts of one edit before MAP_VERSION_CONFLICT (another replica's
#: edit landed each time), with a random pause of up to 2^k ms between them
CAS_ATTEMPTS = 12
#: the least seconds per cell an edit keeps of its budget for writing the new version
#: (above the slowest kind's, a map of noise; :meth:`NamedMaps.write_reserve_s` follows
#: this replica's own writes)
WRITE_S_PER_CELL = 30e-9
#: a content no version uses is dropped only once it is this old (a version being
#: committed right now may be about to use it); when the store is full, this much
GRACE_S, QUOTA_GRACE_S = 600.0, 30.0


class NamedMaps:
    # ---- versions ----------------------------------------------------------------------
    def _check_name(self, name: str) -> None:
        if name in self.bundled:
            raise ReadOnlyMap("bundled maps cannot be changed", {"map_id": name})
        if not NAME.match(name) or CONTENT_ID.match(name):
            raise UnknownMap("a map name is 1-100 of A-Z a-z 0-9 . _ - (starting with a "
                             "letter or digit) and not a content id", {"name": name[:100]})

    def _commit(self, name: str, make, if_version: int | None, kind: str) -> dict:
        """Commit the version ``make(latest record or None, zones)`` builds as
        ``(base grid, zones)``, with compare-and-set retries."""
        self._check_name(name)
        with self._lock:
            local = self._name_locks.setdefault(name, threading.Lock())
        with local:                       # this replica's edits of a name, one at a time
            return self._commit_cas(name, make, if_version, kind)

    def _commit_cas(self, name: str, make, if_version: int | None, kind: str) -> dict:
        for attempt in range(CAS_ATTEMPTS):
            if attempt:
                time.sleep(random.uniform(0, 2 ** min(attempt, 9)) / 1000.0)
            record = self.backend.record(name)
            latest = 0 if record is None else record["latest"]
            if if_version is not None and if_version != latest:
                raise MapVersionConflict(
                    f"the map is at version {latest}, not {if_version}",
                    {"name": name, "version": latest, "if_version": if_version})
            zones = {} if record is None else dict(record.get("zones") or {})
            prev = None if record is None else self.backend.version(name, latest)
            base, effective, zones, parent = make(prev, zones)
            wrote = time.perf_counter()
            # a new upload is ready to plan on when PUT answers; an edit's caches follow
            now = kind == "put"
            base_id = self._store_content(base, {"anonymous": False},
                                          now and effective is base)[0]
            mid = (base_id if effective is base
                   else self._store_content(effective, {"anonymous": False}, now)[0])
            version = {"version": latest + 1, "map_id": mid, "base_id": base_id,
                       "zones": sorted(zones), "kind": kind, "created_at": now_stamp(),
                       "parent": None if prev is None else prev["version"]}
            if self.backend.commit(name, latest, version, zones):
                self._seen(name, latest + 1, mid)
                self.backend.publish({"name": name, "version": latest + 1, "map_id": mid,
                                      **(parent or {})})
                self._prune(name, latest + 1)
                out = self.describe_version(name, version, effective)
                if not now:                   # a PUT's write also prepares its arrays
                    self._write_costs.append((time.perf_counter() - wrote) / base.blocked.size)
                return out
            if if_version is not None:
                raise MapVersionConflict("another edit landed first", {
                    "name": name, "if_version": if_version})
        raise MapVersionConflict(f"{CAS_ATTEMPTS} edits landed while this one was being "
                                 "made; retry", {"name": name})

    def write_reserve_s(self, grid: Grid) -> float:
        """What an edit keeps of its budget for writing a version of ``grid``: 1.25 times the
        slowest per cell of this replica's last edits' writes, and at least
        :data:`WRITE_S_PER_CELL`."""
        return grid.blocked.size * max(WRITE_S_PER_CELL, 1.25 * max(self._write_costs))

    def put_version(self, name: str, grid: Grid, if_version: int | None = None) -> dict:
        """PUT: ``grid`` becomes the name's next version (the zones kept on top)."""
        def make(prev, zones):
            eff = with_zones(grid, zones) if zones else grid
            return grid, eff, zones, None
        return self._commit(name, make, if_version, "put")

    def patch(self, name: str, operations: list[dict], frame: str = "cell",
              if_version: int | None = None) -> dict:
        """PATCH: the operations on the latest version make the next one."""
        ops = parse_operations(operations)
        if frame not in ("cell", "map"):
            raise InvalidRequest("frame must be cell or map", {"frame": frame})

        end = time.perf_counter() + self.edit_timeout_s     # over every attempt

        def make(prev, zones):
            if prev is None:
                raise self._unknown(name)
            effective = self.grid(prev["map_id"])
            base = effective if prev["base_id"] == prev["map_id"] else self.grid(prev["base_id"])
            stop = end - self.write_reserve_s(base)
            new_base = apply_operations(base, ops, frame, stop)
            new_eff = new_base
            if zones:   # the zones win: operations, then the zones again (see module)
                new_eff = with_zones(apply_operations(effective, ops, frame, stop), zones)
            return new_base, new_eff, zones, {"parent_map_id": prev["map_id"],
                                              "operations": operations, "frame": frame}
        return self._commit(name, make, if_version, "patch")

    def put_zone(self, name: str, zone: str, spec: dict, frame: str = "cell") -> dict:
        parse_operations([spec])
        if spec.get("op") == "clear":
            raise InvalidRequest("a zone blocks, marks unknown or sets a cost", {"op": "clear"})

        def make(prev, zones):
            if prev is None:
                raise self._unknown(name)
            zones = {**zones, zone: {**spec, "frame": frame}}
            base = self.grid(prev["base_id"])
            return base, with_zones(base, zones), zones, None
        return self._commit(name, make, None, "zone")

    def delete_zone(self, name: str, zone: str) -> dict:
        def make(prev, zones):
            if prev is None or zone not in zones:
                raise UnknownMap("no such zone", {"name": name, "zone": zone})
            zones = {k: v for k, v in zones.items() if k != zone}
            base = self.grid(prev["base_id"])
            eff = with_zones(base, zones) if zones else base
            return base, eff, zones, None
        return self._commit(name, make, None, "zone-removed")

    def zones(self, name: str) -> dict[str, dict]:
        record = self.backend.record(name)
        if record is None:
            raise self._unknown(name)
        return record.get("zones") or {}

    def versions(self, name: str) -> list[dict]:
        if self.backend.record(name) is None:
            raise self._unknown(name)
        return [self._version_info(name, v) for v in self.backend.versions(name)]

    def _version_info(self, name: str, v: dict) -> dict:
        return {"version": v["version"], "map_id": f"{name}@{v['version']}",
                "content_id": v["map_id"], "kind": v["kind"], "zones": v["zones"],
                "created_at": v["created_at"]}

    def describe_version(self, name: str, v: dict, grid: Grid | None = None) -> dict:
        meta = self.backend.content_meta(v["map_id"])
        if meta is None and grid is None:
            raise self._unknown(f"{name}@{v['version']}")
        meta = {**(meta or {}), **(describe(grid) if grid is not None else {})}
        record = self.backend.record(name) or {}
        return {**{k: meta[k] for k in ("width", "height", "resolution", "origin",
                                        "blocked_cells", "unknown_cells", "cost_layer")
                   if k in meta},
                "map_id": name if v["version"] == record.get("latest") else
                f"{name}@{v['version']}", "name": name, "bundled": False,
                "version": v["version"], "latest_version": record.get("latest"),
                "content_id": v["map_id"], "zones": v["zones"], "kind": v["kind"],
                "created_at": v["created_at"]}

    # ---- pruning -----------------------------------------------------------------------
    @contextmanager
    def pinned(self, ref: str, ttl_s: float):
        """Keep the version ``ref`` resolves to from being pruned while the block runs."""
        if not isinstance(ref, str) or self.kind(ref) != "name":
            yield ref
            return
        name, rec = self._version_of(ref)
        self.backend.pin(name, rec["version"], ttl_s)
        try:
            yield f"{name}@{rec['version']}"
        finally:
            try:
                self.backend.unpin(name, rec["version"])
            except StoreUnavailable:
                pass                       # the pin expires by itself

    def _prune(self, name: str, latest: int) -> None:
        try:
            versions = self.backend.versions(name)
            pinned = self.backend.pinned(name)
            cutoff = time.time() - self.max_age_s
            old = [v for v in versions if v["version"] < latest and v["version"] not in pinned
                   and (v["version"] <= latest - self.keep_versions
                        or epoch(v["created_at"]) < cutoff)]
            if old:
                self.backend.drop_versions(name, [v["version"] for v in old])
                self._collect()
        except StoreUnavailable:
            pass

    def _collect(self, full: bool = False) -> None:
        """Drop contents that no version uses, were not stored anonymously, and are older
        than GRACE_S (QUOTA_GRACE_S when the store is ``full``)."""
        used = set()
        for name in self.backend.names():
            for v in self.backend.versions(name):
                used.update((v["map_id"], v["base_id"]))
        cutoff = time.time() - (QUOTA_GRACE_S if full else GRACE_S)
        for mid in self.backend.content_ids():
            if mid in used:
                continue
            meta = self.backend.content_meta(mid)
            if meta is None or meta.get("anonymous"):
                continue
            if epoch(meta["created_at"]) < cutoff:
                self.backend.delete_content(mid)
