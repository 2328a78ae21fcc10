"""Checks before work (issue 35, findings 7, 8, 9, 11): a step out of turn, too large, or
made while another change is in flight is refused before its body is parsed or the
session decoded; an edit with more vertices than it may take before its parse; the
event streams of a session share one read per poll and decode nothing; and one API key
holds at most its share of the sessions, jobs and streams."""
import threading
import time

import pytest

from app import bodies
from app.fleet_sessions.events import SessionEvents
from app.fleet_sessions.store import LocalSessions
from planner_core.fleet import session as session_module
from tests.helpers.api import assert_error, client

ROWS = ["." * 12] * 6
ROBOTS = [{"id": f"r{i}", "cell": {"x": i, "y": 0}} for i in range(3)]


@pytest.fixture
def counted(monkeypatch):
    """How often a body is parsed and a session decoded."""
    seen = {"parse": 0, "decode": 0}
    parse, loads = bodies.parse_json, session_module.FleetSession.loads.__func__

    def counting_parse(*a, **kw):
        seen["parse"] += 1
        return parse(*a, **kw)

    def counting_loads(cls, raw, execution=None):
        seen["decode"] += 1
        return loads(cls, raw, execution)

    monkeypatch.setattr(bodies, "parse_json", counting_parse)
    monkeypatch.setattr(session_module.FleetSession, "loads", classmethod(counting_loads))
    return seen


def _session(c) -> str:
    assert c.put("/v1/maps/room", json={"map": {"format": "rows", "rows": ROWS}}).status_code \
        in (200, 201)
    r = c.post("/v1/fleets", json={"map_id": "room", "robots": ROBOTS, "model": "omni"})
    assert r.status_code == 201, r.text
    return r.json()["fleet_id"]


def _step(c, fid, t, robots=ROBOTS, **extra):
    return c.post(f"/v1/fleets/{fid}/step", json={"step": t, "robots": robots, **extra})


def test_a_step_is_refused_before_its_parse_when_another_is_in_flight(tmp_path, counted):
    with client(tmp_path) as c:
        fid = _session(c)
        sessions = c.app.state.svc.resources.fleets.sessions
        before = dict(counted)
        with sessions.lease(fid, 30, 0):
            e = assert_error(_step(c, fid, 0), 409, "STEP_CONFLICT")
        assert e["details"]["reason"] == "in_flight"
        assert counted == before, "a refused step was parsed or decoded the session"
        assert _step(c, fid, 0).status_code == 200          # and then it goes


def test_a_progress_call_larger_than_its_robots_need_is_refused_before_its_parse(
        tmp_path, counted):
    with client(tmp_path) as c:
        fid = _session(c)
        before = dict(counted)
        e = assert_error(c.post(f"/v1/fleets/{fid}/progress", json={
            "robots": [{"id": "a", "done": 0}] * 1000}), 413, "PAYLOAD_TOO_LARGE")
        assert e["details"]["robots"] == 3
        assert counted == before


def test_a_step_larger_than_its_robots_need_is_refused_before_its_parse(tmp_path, counted):
    with client(tmp_path) as c:
        fid = _session(c)
        before = dict(counted)
        e = assert_error(_step(c, fid, 0, padding="x" * 80_000), 413, "PAYLOAD_TOO_LARGE")
        assert e["details"]["max_bytes"] < 80_000 and e["details"]["robots"] == 3
        assert counted == before


def test_a_step_out_of_turn_is_refused_without_decoding_the_session(tmp_path, counted):
    with client(tmp_path) as c:
        fid = _session(c)
        assert _step(c, fid, 0).status_code == 200
        moved = _step(c, fid, 1).status_code
        assert moved == 200
        before = counted["decode"]
        for t, reason in ((0, "stale"), (5, "ahead")):
            e = assert_error(_step(c, fid, t), 409, "STEP_CONFLICT")
            assert e["details"]["reason"] == reason
        assert counted["decode"] == before
        assert _step(c, fid, 1).status_code in (200, 409)   # a retry still decodes: fine


def test_another_keys_session_is_not_found_before_the_parse(tmp_path, counted):
    with client(tmp_path, api_key="k1,k2") as c:
        c.headers["X-API-Key"] = "k1"
        fid = _session(c)
        c.headers["X-API-Key"] = "k2"
        before = dict(counted)
        assert_error(_step(c, fid, 0), 404, "UNKNOWN_FLEET")
        assert counted == before


def test_an_edit_with_too_many_vertices_is_refused_before_its_parse(tmp_path, counted):
    poly = [[i % 50, (7 * i) % 50] for i in range(950)]
    with client(tmp_path) as c:
        assert c.put("/v1/maps/room", json={"map": {"format": "rows", "rows": ROWS}}
                     ).status_code in (200, 201)
        before = counted["parse"]
        for url, body, send in (
                ("/v1/maps/room", {"operations": [{"op": "block", "polygon": poly}] * 200},
                 c.patch),
                ("/v1/maps/room/zones/z", {"op": "block", "polygon": poly * 120}, c.put)):
            e = assert_error(send(url, json=body), 413, "PAYLOAD_TOO_LARGE")
            assert e["details"]["values"] > e["details"]["max_values"]
        assert counted["parse"] == before
        ok = c.patch("/v1/maps/room", json={"operations": [{"op": "block", "polygon":
                                                             [[0, 0], [3, 0], [0, 3]]}]})
        assert ok.status_code == 200, ok.text


def test_streams_share_one_read_per_poll_and_decode_nothing(monkeypatch):
    store = LocalSessions(4, 60)
    store.create("f", {"state": b"s", "head": b'{"next_step": 3}', "event": b"e3"}, None)
    reads = {"get": 0}
    get = store.get

    def counting_get(fid, *names):
        reads["get"] += 1
        return get(fid, *names)

    monkeypatch.setattr(store, "get", counting_get)
    events = SessionEvents(store, poll_s=0.05)
    seen = []

    def follow():
        for _ in range(40):
            seen.append(events.latest("f"))
            time.sleep(0.005)

    threads = [threading.Thread(target=follow) for _ in range(32)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert set(seen) == {(2, b"e3")}
    assert reads["get"] <= 2, reads       # the state is never read; the event once
    store.write("f", {"head": b'{"next_step": 4}', "event": b"e4"}, 1)
    time.sleep(0.06)
    assert events.latest("f") == (3, b"e4")


class Holder:
    """What holds a stream's slot (a stream, in the service)."""


def test_a_key_holds_its_share_of_sessions_jobs_and_streams(tmp_path):
    with client(tmp_path, api_key="k1,k2", max_fleets=4, max_jobs=4,
                max_event_streams=4) as c:
        c.headers["X-API-Key"] = "k1"
        fids = [_session(c) for _ in range(2)]
        e = assert_error(c.post("/v1/fleets", json={"map_id": "room", "robots": ROBOTS}),
                         503, "OVERLOADED")
        assert e["details"]["key_max"] == 2
        jobs = c.app.state.svc.jobs
        for _ in range(2):
            jobs.submit("plan", {"map_id": "room", "start": {"x": 0, "y": 0},
                                 "goal": {"x": 5, "y": 5}}, owner="k1-digest")
        with pytest.raises(Exception) as refused:
            jobs.submit("plan", {"map_id": "room", "start": {"x": 0, "y": 0},
                                 "goal": {"x": 5, "y": 5}}, owner="k1-digest")
        assert getattr(refused.value, "code", None) == "OVERLOADED"
        assert _step(c, fids[0], 0).status_code == 200
        for _ in range(6):             # a stream that ends gives its slot back
            r = c.get(f"/v1/fleets/{fids[0]}/events", params={"limit": 1})
            assert r.status_code == 200 and "id: 0\nevent: step" in r.text, r.text[:200]
        streams = c.app.state.svc.resources.fleets.streams
        held = [Holder() for _ in range(2)]
        for h in held:
            streams.take("k1-digest", h)
        with pytest.raises(Exception) as refused:
            streams.take("k1-digest", Holder())
        assert getattr(refused.value, "code", None) == "OVERLOADED"
        c.headers["X-API-Key"] = "k2"            # the other key still gets its share
        assert c.post("/v1/fleets", json={"map_id": "room", "robots": ROBOTS}
                      ).status_code == 201
        jobs.submit("plan", {"map_id": "room", "start": {"x": 0, "y": 0},
                             "goal": {"x": 5, "y": 5}}, owner="k2-digest")
        streams.take("k2-digest", Holder())
        c.headers["X-API-Key"] = "k1"
        assert c.delete(f"/v1/fleets/{fids[0]}").status_code == 204
        assert _session(c)                        # its slot back once it ends one


def test_a_key_lists_its_own_sessions_at_a_glance(tmp_path, counted):
    with client(tmp_path, api_key="k1,k2") as c:
        c.headers["X-API-Key"] = "k1"
        mine = {_session(c), _session(c)}
        assert _step(c, sorted(mine)[0], 0).status_code == 200
        c.headers["X-API-Key"] = "k2"
        theirs = _session(c)
        before = counted["decode"]
        listed = c.get("/v1/fleets").json()["fleets"]
        assert [f["fleet_id"] for f in listed] == [theirs]
        c.headers["X-API-Key"] = "k1"
        listed = {f["fleet_id"]: f for f in c.get("/v1/fleets").json()["fleets"]}
        assert set(listed) == mine
        assert counted["decode"] == before               # heads only
        stepped = listed[sorted(mine)[0]]
        assert stepped["step"] == 1 and stepped["robots"] == 3 and stepped["map_id"] == "room"
        assert stepped["done"] == 0 and stepped["errands_per_minute"] == 0
        assert 0 <= stepped["last_change_s"] < 60
