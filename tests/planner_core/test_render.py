"""Overlay pictures: readable cells on small maps, bounded size on large ones."""
import io

import numpy as np
from PIL import Image

from planner_core import Grid, plan
from planner_core.render import BLOCKED, FREE, GOAL, GRID_PATH, PALETTE, START, render_overlay


def test_small_map_has_big_cells_and_the_map_colours():
    b = np.zeros((30, 30), bool)
    b[10, 5:25] = True
    g = Grid(b)
    r = plan(g, (0, 0), (29, 29), "astar", expanded_mask=True)
    im = Image.open(io.BytesIO(render_overlay(g, [r]))).convert("RGB")
    assert im.width >= 30 * 20          # cells of 24 px
    colours = {c for _, c in im.getcolors(1 << 20)}
    assert FREE in colours and BLOCKED in colours


def test_large_maps_are_scaled_down_to_bounded_pictures():
    rng = np.random.default_rng(0)
    b = rng.random((2500, 4000)) < 0.1
    b[0, 0] = b[-1, -1] = False
    g = Grid(b)
    r = plan(g, (0, 0), (3999, 2499), "jps")
    im = Image.open(io.BytesIO(render_overlay(g, [r] * 4)))
    assert im.width <= 4 * 800 + 3 * 8 and im.height <= 800 + 60


def test_every_colour_the_path_is_drawn_in_is_in_the_legend():
    b = np.zeros((30, 30), bool)
    b[10, 5:25] = True
    g = Grid(b)
    r = plan(g, (0, 0), (29, 29), "astar", expanded_mask=True)
    im = np.asarray(Image.open(io.BytesIO(render_overlay(g, [r]))).convert("RGB"))
    legend = {tuple(c) for c in im[-24:].reshape(-1, 3)}        # the legend's strip
    panel = {tuple(c) for c in im[:-24].reshape(-1, 3)}
    assert PALETTE[0] in panel and PALETTE[0] in legend
    for colour in (GRID_PATH, START, GOAL):
        assert colour in legend
