"""Map readers: MovingAI, PNG/PGM with map_server semantics, ROS YAML, the JSON encodings."""
import base64
import io

import numpy as np
import pytest
from PIL import Image

from planner_core import PlanningError
from planner_core.formats import decode_map_bytes, load_map_file
from planner_core.formats.json_maps import grid_from_input
from planner_core.formats.movingai import format_movingai, parse_movingai


def code(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


def test_movingai_roundtrip_and_errors(tmp_path):
    g = parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\nTG.\n")
    assert g.blocked.tolist() == [[False, True, False], [True, False, False]]
    assert parse_movingai(format_movingai(g)).blocked.tolist() == g.blocked.tolist()
    for text in ("", "type octile\nheight 2\nwidth 3\nmap\n...\n", "type octile\nheight x\n"
                 "width 3\nmap\n", "type octile\nheight 1\nwidth 3\nmap\n.?.\n",
                 "type octile\nheight 2\nwidth 3\nmap\n...\n..\n",
                 "type octile\nheight 0\nwidth 0\nmap\n"):
        assert code(parse_movingai, text).code == "INVALID_MAP", text
    assert code(parse_movingai, "type octile\nheight 5000\nwidth 5000\nmap\n").code == "MAP_TOO_LARGE"


def png_bytes(arr, mode="L"):
    buf = io.BytesIO()
    Image.fromarray(arr, mode).save(buf, format="PNG")
    return buf.getvalue()


def test_png_trinary_semantics():
    # 0 = black (occupied), 255 = white (free), 205 = map_saver unknown
    arr = np.array([[0, 255, 205], [100, 240, 30]], np.uint8)
    g = decode_map_bytes(png_bytes(arr))
    # p = 1 - v/255: 100 -> 0.61 (between the thresholds: unknown), 30 -> 0.88 (occupied)
    assert g.blocked.tolist() == [[True, False, False], [False, False, True]]
    assert g.unknown.tolist() == [[False, False, True], [True, False, False]]
    neg = decode_map_bytes(png_bytes(arr), negate=True)
    assert neg.blocked.tolist() == [[False, True, True], [False, True, False]]
    # transparent pixels are unknown
    rgba = np.zeros((1, 2, 4), np.uint8)
    rgba[..., :3] = 255
    rgba[0, 0, 3] = 255
    g = decode_map_bytes(png_bytes(rgba, "RGBA"))
    assert g.unknown.tolist() == [[False, True]] and not g.blocked.any()


def test_pgm_and_ros_yaml(tmp_path):
    arr = np.array([[0, 254], [254, 254]], np.uint8)
    pgm = b"P5\n2 2\n255\n" + arr.tobytes()
    (tmp_path / "m.pgm").write_bytes(pgm)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    g = load_map_file(tmp_path / "m.yaml")
    assert g.blocked.tolist() == [[True, False], [False, False]]
    assert g.resolution == 0.05 and g.origin == (-1.0, 2.0)
    # world frame, ROS convention: the bottom-left cell's centre
    assert g.cell_to_world(0, 1) == pytest.approx((-1.0 + 0.025, 2.0 + 0.025))
    (tmp_path / "bad.yaml").write_text("image: [\n")
    assert code(load_map_file, tmp_path / "bad.yaml").code == "INVALID_MAP"


@pytest.mark.parametrize("data", [b"", b"\x89PNG\r\n\x1a\n" + b"\0" * 20, b"GIF89a....",
                                  b"P5\n2 2\n255\n\x00", b"hello world"])
def test_bad_files(data):
    assert code(decode_map_bytes, data, "x.png").code == "INVALID_MAP"


def test_decompression_bomb_header_rejected_before_decoding():
    big = png_bytes(np.zeros((1, 1), np.uint8))
    # rewrite IHDR to claim 100000 x 100000 (CRC mismatch is irrelevant: size is checked first)
    import struct
    import zlib
    ihdr = struct.pack(">IIBBBBB", 100000, 100000, 8, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    bomb = big[:8] + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk)) + big[33:]
    assert code(decode_map_bytes, bomb).code == "MAP_TOO_LARGE"


def test_json_encodings():
    rows = grid_from_input({"format": "rows", "rows": ["..@", "@.."]})
    cells = grid_from_input({"format": "cells", "cells": [[0, 0, 1], [1, 0, 0]]})
    assert rows.blocked.tolist() == cells.blocked.tolist()
    og = grid_from_input({"format": "occupancy_grid", "width": 3, "height": 2,
                          "resolution": 0.1, "origin": {"x": 1, "y": 2},
                          "data": [100, 0, 0, 0, 0, -1]})
    # data row 0 is the bottom row (y = height - 1)
    assert og.blocked.tolist() == [[False, False, False], [True, False, False]]
    assert og.unknown.tolist() == [[False, False, True], [False, False, False]]
    png = grid_from_input({"format": "png_base64", "data": base64.b64encode(
        png_bytes(np.array([[255, 0]], np.uint8))).decode()})
    assert png.blocked.tolist() == [[False, True]]
    mai = grid_from_input({"format": "movingai", "text": "type octile\nheight 1\nwidth 2\nmap\n.@\n"})
    assert mai.blocked.tolist() == [[False, True]]
    bad = [{"format": "rows", "rows": ["..", "."]}, {"format": "rows", "rows": "..."},
           {"format": "cells", "cells": [[0, 2]]}, {"format": "cells", "cells": [[0, "a"]]},
           {"format": "cells", "cells": []}, {"format": "cells", "cells": [[]]},
           {"format": "occupancy_grid", "width": 2, "height": 2, "data": [0, 0, 0]},
           {"format": "occupancy_grid", "width": 1, "height": 1, "data": [101]},
           {"format": "png_base64", "data": "!!!"}, {"format": "tiff"}, [1, 2],
           {"format": "rows", "rows": ["."], "resolution": -1},
           {"format": "rows", "rows": ["."], "origin": {"x": "a"}}]
    for m in bad:
        assert code(grid_from_input, m).code == "INVALID_MAP", m
    assert code(grid_from_input, {"format": "cells", "cells": [[0] * 10] * 10},
                max_cells=50).code == "MAP_TOO_LARGE"


def err(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


def test_cost_layer_inputs():
    og = grid_from_input({"format": "occupancy_grid", "width": 3, "height": 1,
                          "data": [0, 50, 100]})
    assert og.blocked.tolist() == [[False, False, True]]
    assert og.cost.tolist() == [[1.0, 2.0, 1.0]]           # 1 + 2 * 50 / 100
    assert grid_from_input({"format": "occupancy_grid", "width": 2, "height": 1,
                            "data": [0, 50], "cost_scale": 0}).cost is None
    arr = np.array([[255, 128, 0]], np.uint8)
    buf = io.BytesIO()
    Image.fromarray(arr, "L").save(buf, format="PNG")
    data = base64.b64encode(buf.getvalue()).decode()
    scale = grid_from_input({"format": "png_base64", "data": data, "mode": "scale"})
    assert scale.blocked.tolist() == [[False, False, True]] and scale.unknown is None
    # map_server's scale value rint((occ - free) / (occ_th - free) * 100) as a cost
    assert scale.cost[0, 1] == pytest.approx(1 + 2 * round((1 - 128 / 255 - 0.196) / (0.65 - 0.196) * 100) / 100)
    tri = grid_from_input({"format": "png_base64", "data": data})
    assert tri.cost is None and tri.unknown.tolist() == [[False, True, False]]
    cells = grid_from_input({"format": "cells", "cells": [[0, 0]], "costs": [[1, 3.5]]})
    assert cells.cost.tolist() == [[1.0, 3.5]]
    for bad in ([[1]], [[0.5, 1]], [[1, "x"]]):
        assert err(grid_from_input, {"format": "cells", "cells": [[0, 0]], "costs": bad}).code == "INVALID_MAP"


DECODE_PEAK = r"""
import io, json, numpy as np
from PIL import Image
from planner_core.formats.image import decode_image
def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            return int(line.split()[1]) * 1024
n = 4096
a = np.full((n, n, 4), 255, np.uint8)
a[::97, :, :3] = 0
buf = io.BytesIO()
Image.fromarray(a, "RGBA").save(buf, format="PNG")
data = buf.getvalue()
del a, buf
before = hwm()
g = decode_image(data)
print(json.dumps({"bytes": len(data), "rise": hwm() - before, "blocked": int(g.blocked.sum())}))
"""


def test_a_small_rgba_png_of_a_huge_map_decodes_in_bounded_memory():
    """A 75 KB RGBA 4096² PNG once cost +650 MB while decoding (float copies of every
    channel); bands of rows keep it to a few bytes per pixel."""
    import json
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-c", DECODE_PEAK], capture_output=True, text=True,
                       timeout=300)
    out = json.loads(r.stdout)
    assert out["bytes"] < 200_000 and out["blocked"] == 43 * 4096
    assert out["rise"] < 8 * 4096 * 4096, out          # measured: ~4.5 bytes per pixel
