"""ROS map files: PGM/PNG + YAML pairs written by the library's own writer read back with
every origin, yaw, negate, mode and threshold, checked cell by cell against map_server's
formulas computed here, and world coordinates against the map_server transform."""
import math

import numpy as np
import pytest
import yaml
from PIL import Image

from planner_core import Grid
from planner_core.formats.ros_yaml import load_ros_yaml, parse_ros_yaml, save_ros_map

CASES = [
    dict(mode="trinary", negate=False, occupied_thresh=0.65, free_thresh=0.196,
         origin=(-15.1, -25.0), yaw=0.0, resolution=0.03),
    dict(mode="trinary", negate=True, occupied_thresh=0.7, free_thresh=0.3,
         origin=(2.5, 1.0), yaw=0.7, resolution=0.05),
    dict(mode="scale", negate=False, occupied_thresh=0.65, free_thresh=0.25,
         origin=(0.0, 0.0), yaw=-2.5, resolution=0.1),
    dict(mode="scale", negate=True, occupied_thresh=0.9, free_thresh=0.1,
         origin=(-3.0, 4.0), yaw=math.pi / 2, resolution=1.0),
    dict(mode="raw", negate=False, occupied_thresh=0.65, free_thresh=0.196,
         origin=(10.0, -10.0), yaw=0.3, resolution=0.025),
]


def _grid(rng, case):
    h, w = 23, 31
    blocked = rng.random((h, w)) < 0.15
    unknown = ~blocked & (rng.random((h, w)) < 0.1)
    cost = None
    if case["mode"] in ("scale", "raw"):
        v = rng.integers(0, 60, (h, w)).astype(float)     # occupancy values 0..59
        graded = ~blocked & ~unknown & (rng.random((h, w)) < 0.3)
        cost = np.where(graded, 1.0 + 2.0 * v / 100.0, 1.0)
    return Grid(blocked, unknown=unknown, cost=cost, resolution=case["resolution"],
                origin=case["origin"], yaw=case["yaw"])


def _map_server(pixels: np.ndarray, meta: dict):
    """nav2_map_server's classification of an 8-bit grey (+ alpha) image: occupancy per
    cell as -1 unknown, 100 obstacle, 0 free, or the scaled value (scale, raw)."""
    grey = pixels[..., 0].astype(float) if pixels.ndim == 3 else pixels.astype(float)
    alpha = pixels[..., 1] if pixels.ndim == 3 else np.full(grey.shape, 255)
    if meta["mode"] == "raw":
        out = grey.copy()
        out[grey > 100] = -1
        return out
    shade = grey / 255.0
    occ = shade if meta["negate"] else 1.0 - shade
    out = np.full(grey.shape, -1.0)
    out[occ > meta["occupied_thresh"]] = 100
    out[occ < meta["free_thresh"]] = 0
    if meta["mode"] == "scale":
        mid = (occ >= meta["free_thresh"]) & (occ <= meta["occupied_thresh"])
        ratio = (occ - meta["free_thresh"]) / (meta["occupied_thresh"] - meta["free_thresh"])
        out[mid] = np.rint(ratio[mid] * 100)
        out[alpha != 255] = -1
    return out


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c['mode']}-negate{c['negate']}")
def test_written_pairs_read_back_as_map_server_reads_them(tmp_path, case):
    rng = np.random.default_rng(len(tmp_path.name))
    g = _grid(rng, case)
    pgm, yml = save_ros_map(g, tmp_path / "m", mode=case["mode"], negate=case["negate"],
                            occupied_thresh=case["occupied_thresh"],
                            free_thresh=case["free_thresh"])
    meta = yaml.safe_load(yml.read_text())
    assert meta["origin"] == pytest.approx([*case["origin"], case["yaw"]])
    back = load_ros_yaml(yml)
    assert np.array_equal(back.blocked, g.blocked)
    assert np.array_equal(back.unknown if back.unknown is not None else
                          np.zeros(g.shape, bool), g.unknown)
    if g.cost is not None:
        assert back.cost is not None
        assert np.allclose(back.cost, g.cost, atol=0.021)    # one occupancy step
    # the reader against map_server's formulas on the very pixels written
    occ = _map_server(np.array(Image.open(pgm)), meta)
    assert np.array_equal(back.blocked, occ >= (100 if meta["mode"] != "raw"
                                                else meta["occupied_thresh"] * 100))
    assert np.array_equal(back.unknown if back.unknown is not None else
                          np.zeros(g.shape, bool), occ < 0)
    # world coordinates: origin + R(yaw) · ((x + 0.5) r, (h - 1 - y + 0.5) r)
    r, (ox, oy), yaw = case["resolution"], case["origin"], case["yaw"]
    for x, y in [(0, 0), (30, 22), (7, 11)]:
        lx, ly = (x + 0.5) * r, (g.height - 1 - y + 0.5) * r
        want = (ox + math.cos(yaw) * lx - math.sin(yaw) * ly,
                oy + math.sin(yaw) * lx + math.cos(yaw) * ly)
        assert back.cell_to_world(x, y) == pytest.approx(want)
        px, py = back.from_world(*want)
        assert (px, py) == pytest.approx((x + 0.5, y + 0.5))


def test_the_issue_example_origin():
    """-F resolution=0.03 -F origin=-15.1,-25,0 on a warehouse PGM: ROS puts the top-left
    cell's centre at (origin_x + 0.015, origin_y + (h - 0.5) * 0.03)."""
    g = Grid(np.zeros((1580, 100), bool), resolution=0.03, origin=(-15.1, -25.0))
    assert g.cell_to_world(60, 0) == pytest.approx((-15.1 + 60.5 * 0.03, -25.0 + 1579.5 * 0.03))


def test_numbers_in_exponent_form_read_as_map_server_reads_them():
    """yaml-cpp (map_server) reads ``5e-2`` as a number; YAML 1.1 alone would make it a
    string and the field would be refused."""
    m = parse_ros_yaml("image: a.pgm\nresolution: 5e-2\norigin: [1E1, -2e-1, +0e0]\n"
                       "occupied_thresh: 6.5e-1\nfree_thresh: 196E-3\n")
    assert (m.resolution, m.origin, m.yaw) == (0.05, (10.0, -0.2), 0.0)
    assert (m.occupied_thresh, m.free_thresh) == (0.65, 0.196)
    assert parse_ros_yaml("image: a.pgm\nresolution: 1\n").resolution == 1.0


def test_yaml_errors_name_the_field():
    from planner_core.errors import InvalidMap
    for text, field in [("resolution: x\n", "resolution"), ("resolution: 1\norigin: 5\n", "origin"),
                        ("resolution: 1\norigin: [1.0, 2.0]\n", "origin"),
                        ("resolution: 1\nmode: fancy\n", "mode"), ("image: a.pgm\n", None)]:
        with pytest.raises(InvalidMap) as e:
            parse_ros_yaml(text)
        if field:
            assert e.value.details["field"] == field


@pytest.mark.parametrize("text", [
    # a "billion laughs": 9 levels of aliases, a few hundred bytes
    "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + k)}: &{chr(98 + k)} [" + ", ".join([f"*{chr(97 + k)}"] * 9) + "]\n"
        for k in range(8)) + "resolution: 0.05\nimage: *i\n",
    "resolution: 0.05\nimage: " + "[" * 10000 + "]" * 10000 + "\n",
    "resolution: " + "9" * 5000 + "\n",
    "resolution: " + "9" * 400 + "\n",
    "resolution: 0.05\norigin: [" + "1" * 400 + ", 0, 0]\n",
    "resolution: .nan\n",
    "resolution: 0.05\norigin: [1e400, 0, 0]\n",
    "resolution: 0.05\nmode: [trinary]\n",
    "resolution: 0.05\nimage: {a: 1}\n",
])
def test_hostile_yaml_is_refused_quickly_as_invalid_map(text):
    """Aliases, deep nesting, huge or non-finite numbers and wrong types: INVALID_MAP (the
    parser never builds more than the text holds, and no error message reprs a value
    whole)."""
    from planner_core.errors import InvalidMap
    with pytest.raises(InvalidMap) as e:
        parse_ros_yaml(text)
    assert len(str(e.value.details)) < 300
