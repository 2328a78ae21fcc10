"""Multipart map uploads: the map file, its optional ROS map YAML, and the frame and image
options as form fields (explicit fields win over the YAML's)."""
from __future__ import annotations

import asyncio
import math

from planner_core.errors import InvalidRequest
from planner_core.formats.ros_yaml import parse_ros_yaml

from .planner import MapSource
from .schemas import _UploadFields

IMAGE_FIELDS = ("negate", "occupied_thresh", "free_thresh", "mode")


def form_numbers(text: str, field: str, what: str) -> list[float]:
    """A form field of two or three comma-separated finite numbers (``what`` says which,
    for the error), or INVALID_REQUEST naming the field."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise InvalidRequest(f"{field} must be {what}: two or three finite numbers "
                             "separated by commas", {"field": field, "value": text[:80]})
    return values


def form_point(text: str, field: str) -> dict:
    """A form field ``x,y[,theta]`` as an API point."""
    values = form_numbers(text, field, "x,y[,theta]")
    return {"x": values[0], "y": values[1], **({"theta": values[2]} if len(values) == 3
                                               else {})}


def _origin(text: str) -> tuple[tuple[float, float], float]:
    values = form_numbers(text, "origin", "x,y[,yaw] (metres, radians)")
    return (values[0], values[1]), (values[2] if len(values) == 3 else 0.0)


async def upload_source(form: _UploadFields) -> MapSource:
    data = await form.map.read()
    options: dict = {}
    frame: dict = {}
    if form.map_yaml is not None:
        # parsed on a thread: up to 64 KB of YAML is milliseconds of pure Python
        meta = await asyncio.to_thread(parse_ros_yaml, await form.map_yaml.read(),
                                       form.map_yaml.filename or "map_yaml")
        options = meta.image_options()
        frame = {"resolution": meta.resolution, "origin": meta.origin, "yaw": meta.yaw}
    for name in IMAGE_FIELDS:
        value = getattr(form, name)
        if value is not None:
            options[name] = value
    if form.resolution is not None:
        frame["resolution"] = form.resolution
    if form.origin is not None:
        frame["origin"], frame["yaw"] = _origin(form.origin)
    return MapSource(upload=data, filename=form.map.filename or "", image_options=options,
                     frame=frame)
