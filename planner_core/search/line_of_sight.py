"""Exact line of sight between cell centres, as strict as the movement model.

The segment between the centres of two cells is walked cell by cell with integer
arithmetic (a supercover walk). Every cell whose interior it crosses must be free. Where it
passes exactly through a grid corner it moves diagonally, and then — as a diagonal step
does — it needs both side cells free unless corner cutting is on. So a segment never
crosses a blocked cell and, without corner cutting, never squeezes between two diagonally
touching blocked cells.
"""
from numba import njit


@njit(cache=True, nogil=True)
def line_of_sight(blocked, stride, a, b, corner_cutting):
    """True when the segment between flat cells ``a`` and ``b`` is clear."""
    x, y = a % stride, a // stride
    bx, by = b % stride, b // stride
    nx, ny = abs(bx - x), abs(by - y)
    sx = 1 if bx > x else -1
    sy = 1 if by > y else -1
    ix = 0
    iy = 0
    while ix < nx or iy < ny:
        # compare the parameters of the next vertical and horizontal grid-line crossings
        t = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
        if t == 0:
            if not corner_cutting and (blocked[y * stride + x + sx]
                                       or blocked[(y + sy) * stride + x]):
                return False
            x += sx
            y += sy
            ix += 1
            iy += 1
        elif t < 0:
            x += sx
            ix += 1
        else:
            y += sy
            iy += 1
        if blocked[y * stride + x]:
            return False
    return True
