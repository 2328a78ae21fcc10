"""Size limits shared by the readers."""
from ..errors import InvalidMap, MapTooLarge

#: default largest map, in cells (4096²)
DEFAULT_MAX_CELLS = 4096 * 4096


def check_size(width: int, height: int, max_cells: int) -> None:
    """Raise INVALID_MAP for an empty map and MAP_TOO_LARGE past ``max_cells``."""
    if width <= 0 or height <= 0:
        raise InvalidMap("the map is empty", {"width": width, "height": height})
    if width * height > max_cells:
        raise MapTooLarge(f"{width}x{height} exceeds {max_cells} cells",
                            {"width": width, "height": height, "max_cells": max_cells})
