"""The one options validator: every option's JSON type and range, presets and fixed
values, and its JSON schema."""
import pytest

from planner_core import ALGORITHMS, PlanningError
from planner_core.options import OPTION_NAMES, OPTIONS_SCHEMA, PlanOptions, parse_options
from planner_core.planning import resolve_options

BAD = [
    ("connectivity", [True, 8.0, "8", 6, None, [8]]),
    ("corner_cutting", [1, "true", None, {}]),
    ("allow_unknown", [0, "no", []]),
    ("heuristic", [[], {}, 3, "euclid", True]),
    ("weight", ["fast", [], 0.5, float("nan"), True, None]),
    ("smoothing", [None, [], "smooth", 1]),
    ("unknown_cost", [0.5, "2", None]),
    ("inflation_radius", [-1, 65, "1", float("inf")]),
    ("goal_tolerance", [-0.1, 2000, []]),
    ("robot_radius_m", [-1, "0.2", [0.2]]),
    ("max_expansions", [0, 1.5, 10 ** 13, "10"]),
    ("timeout_ms", [0, -5, "100", float("nan")]),
]


@pytest.mark.parametrize("name,values", BAD, ids=[b[0] for b in BAD])
def test_every_option_checks_its_type_and_range(name, values):
    for v in values:
        with pytest.raises(PlanningError) as e:
            parse_options({name: v}, PlanOptions())
        assert e.value.code == "INVALID_REQUEST" and e.value.details["option"] == name, v


def test_unknown_and_conflicting_options():
    for raw, why in [({"nope": 1}, "unknown"), ({"connectivity": 4, "corner_cutting": True},
                                                "corner_cutting"),
                     ({"robot_radius_m": 0.2, "inflation_radius": 1}, "robot_radius_m")]:
        with pytest.raises(PlanningError) as e:
            parse_options(raw, PlanOptions())
        assert why in str(e.value.details), raw
    with pytest.raises(PlanningError):
        parse_options([("connectivity", 4)], PlanOptions())


def test_presets_fixed_values_and_the_cache_tell_true_from_one():
    astar = ALGORITHMS["astar"]
    assert resolve_options(astar, {"weight": 1}).weight == 1.0
    with pytest.raises(PlanningError):
        resolve_options(astar, {"corner_cutting": 1})           # 1 is not a boolean
    assert resolve_options(astar, {"corner_cutting": True}).corner_cutting is True
    with pytest.raises(PlanningError) as e:
        resolve_options(ALGORITHMS["dijkstra"], {"heuristic": "octile"})
    assert e.value.details["required"] == "zero"
    assert resolve_options(ALGORITHMS["adaptive_astar"], {}).weight == "adaptive"
    assert resolve_options(astar, {"connectivity": 4}).heuristic_name == "manhattan"


def test_monotone_keys_pick_the_radix_heap():
    assert PlanOptions().monotone
    assert not PlanOptions(weight=1.5).monotone
    assert not PlanOptions(weight="adaptive").monotone
    assert not PlanOptions(heuristic="manhattan").monotone       # inadmissible on 8-conn


def test_the_json_schema_lists_exactly_the_options():
    assert set(OPTIONS_SCHEMA["properties"]) == set(OPTION_NAMES)
    assert OPTIONS_SCHEMA["additionalProperties"] is False
