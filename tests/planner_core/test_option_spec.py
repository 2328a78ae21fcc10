"""Options declared once: for the planning and the fleet options alike, the parser and the
JSON schema made from one declaration agree on every value (jsonschema is the judge), and
the schema's defaults are the dataclass's."""
import jsonschema
import pytest

from planner_core.errors import PlanningError
from planner_core.fleet.plan import FLEET_SPEC
from planner_core.options import SPEC

SAMPLES = [None, True, False, 0, 1, 3, 4, 8, 1.5, 0.5, -1, -0.1, 64, 65, 1000, 2000,
           10 ** 12, 10 ** 13, 2 ** 31, 600_000, 600_001, "x", "adaptive", "octile",
           "none", "redundant_point_deletion", "rotation", "omni", [], {}]


@pytest.mark.parametrize("spec", [SPEC, FLEET_SPEC], ids=["plan", "fleet"])
def test_the_parser_and_the_schema_agree_on_every_value(spec):
    schema = spec.schema()
    for name in spec.names:
        prop = schema["properties"][name]
        for v in SAMPLES:
            try:
                spec.parse({name: v})
                parsed = True
            except PlanningError as e:
                assert e.code == "INVALID_REQUEST" and e.details["option"] == name
                parsed = False
            valid = jsonschema.Draft202012Validator(prop).is_valid(v)
            assert parsed == valid, (name, v, prop)


@pytest.mark.parametrize("spec", [SPEC, FLEET_SPEC], ids=["plan", "fleet"])
def test_defaults_and_unknown_options(spec):
    assert spec.parse({}) == spec.cls()
    for name, default in spec.defaults.items():
        assert getattr(spec.cls(), name) == default
    with pytest.raises(PlanningError) as e:
        spec.parse({"no_such_option": 1})
    assert e.value.details["unknown"] == ["no_such_option"]
