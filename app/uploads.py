"""Multipart map uploads: the map file, its optional ROS map YAML, and the frame and image
options as form fields (explicit fields win over the YAML's)."""
from __future__ import annotations

import asyncio

from planner_core.formats.ros_yaml import parse_ros_yaml

from .sources import MapSource
from .schemas import UploadFields, form_numbers

IMAGE_FIELDS = ("negate", "occupied_thresh", "free_thresh", "mode")


def _origin(text: str) -> tuple[tuple[float, float], float]:
    values = form_numbers(text, "origin", "x,y[,yaw] (metres, radians)")
    return (values[0], values[1]), (values[2] if len(values) == 3 else 0.0)


async def upload_source(form: UploadFields) -> MapSource:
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
