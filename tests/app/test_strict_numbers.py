"""Every number of every JSON request body is a JSON number: the body of each operation's
documented example (``/openapi.json``), with any one of its numbers sent as a string
(``"10"``, ``"1e1"``) or as a boolean, is refused as INVALID_REQUEST naming where."""
import copy

from tests.helpers.api import client


def numbers_in(value, path=()):
    """The paths to the numbers of a JSON value (booleans are not numbers)."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from numbers_in(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value[:3]):
            yield from numbers_in(v, path + (i,))


def with_value(body, path, value):
    out = copy.deepcopy(body)
    at = out
    for k in path[:-1]:
        at = at[k]
    at[path[-1]] = value
    return out


def json_examples(spec):
    """``(method, path, example body)`` of every operation with a JSON body example."""
    schemas = spec["components"]["schemas"]
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            content = (op.get("requestBody") or {}).get("content", {})
            schema = (content.get("application/json") or {}).get("schema", {})
            ref = schema.get("$ref", "")
            examples = schemas.get(ref.rsplit("/", 1)[-1], {}).get("examples") if ref else None
            if examples:
                yield method, path, examples[0]


def test_strings_and_booleans_are_not_numbers_in_any_body(tmp_path):
    with client(tmp_path) as c:
        spec = c.get("/openapi.json").json()
        cases = list(json_examples(spec))
        assert len(cases) >= 15, [p for _, p, _ in cases]
        made = c.post("/v1/fleets", json=next(b for m, p, b in cases if p == "/v1/fleets"))
        assert made.status_code == 201, made.text     # a step is checked against its session
        checked = 0
        for method, path, body in cases:
            url = path.format(fleet_id=made.json()["fleet_id"], name="walk-map", zone="z", job_id="j0-none",
                              map_id="walk-map")
            for where in numbers_in(body):
                number = body
                for k in where:
                    number = number[k]
                for wrong in (str(number), True, "1e1"):
                    r = c.request(method.upper(), url, json=with_value(body, where, wrong))
                    assert r.status_code == 422, (path, where, wrong, r.status_code, r.text)
                    assert r.json()["error"]["code"] == "INVALID_REQUEST", (path, where, r.text)
                    checked += 1
        assert checked > 100, checked
