"""Still water in a closed-bottom open tank: the hydrostatic test case."""

from __future__ import annotations

import numpy as np

from .geometry import fill_box, lattice_count, tank_walls
from .scene import Scene


def still_water(dim: int, dx: float, layers: int, tank_length: float, tank_height: float,
                water_depth: float, tank_width: float = 1.0) -> Scene:
    snap = lambda v: lattice_count(v, dx) * dx  # noqa: E731
    if dim == 2:
        tank_hi = np.array([snap(tank_length), snap(tank_height)])
        water_hi = np.array([tank_hi[0], snap(water_depth)])
    else:
        tank_hi = np.array([snap(tank_length), snap(tank_width), snap(tank_height)])
        water_hi = np.array([tank_hi[0], tank_hi[1], snap(water_depth)])
    lo = np.zeros(dim)
    return Scene(
        fluid=fill_box(lo, water_hi, dx), boundary=tank_walls(lo, tank_hi, dx, layers),
        water_level=water_hi[-1], water_height=water_hi[-1], tank_lower=lo, tank_upper=tank_hi,
        wet_lower=lo, wet_upper=water_hi, info={"water_depth": water_hi[-1]},
    )
