"""Size limits shared by the readers."""
from math import isqrt

from ..errors import InvalidMap, MapTooLarge

#: default largest map, in cells (4096²)
DEFAULT_MAX_CELLS = 4096 * 4096


def check_size(width: int, height: int, max_cells: int) -> None:
    """Raise INVALID_MAP for an empty map and MAP_TOO_LARGE past ``max_cells``, or past the
    cells it has once padded by a blocked border for the search (what the square map of
    ``max_cells`` has then: a 1×N strip would triple its search arrays)."""
    if width <= 0 or height <= 0:
        raise InvalidMap("the map is empty", {"width": width, "height": height})
    if width * height > max_cells:
        raise MapTooLarge(f"{width}x{height} exceeds {max_cells} cells",
                          {"width": width, "height": height, "max_cells": max_cells})
    padded, most = (width + 2) * (height + 2), (isqrt(max_cells) + 2) ** 2
    if padded > most:
        raise MapTooLarge(f"{width}x{height} is {padded} cells with the search's border, "
                          f"more than {most}: a map this thin is refused",
                          {"width": width, "height": height, "padded_cells": padded,
                           "max_padded_cells": most})
