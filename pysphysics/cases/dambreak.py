"""Dam break: a water column against the left wall of an open tank.

Default geometry (Martin & Moyce 1952, Phil. Trans. R. Soc. A 244, 312; the classic SPH validation,
e.g. DualSPHysics CaseDambreakVal2D): column a = 1 m wide and 2a high in a tank 4a long.
"""

from __future__ import annotations

import numpy as np

from .geometry import fill_box, lattice_count, tank_walls
from .scene import Scene


def dambreak(dim: int, dx: float, layers: int, tank_length: float, tank_height: float,
             column_width: float, column_height: float, tank_width: float = 1.0,
             column_depth: float = 1.0) -> Scene:
    """Build the particles of a dam break. Lengths in m; in 3D the y extent is the width."""
    # Snap sizes to the lattice so the walls and the water meet exactly.
    snap = lambda v: lattice_count(v, dx) * dx  # noqa: E731
    if dim == 2:
        tank_lo = np.array([0.0, 0.0])
        tank_hi = np.array([snap(tank_length), snap(tank_height)])
        col_hi = np.array([snap(column_width), snap(column_height)])
    else:
        tank_lo = np.zeros(3)
        tank_hi = np.array([snap(tank_length), snap(tank_width), snap(tank_height)])
        col_hi = np.array([snap(column_width), snap(column_depth), snap(column_height)])
    fluid = fill_box(tank_lo, col_hi, dx)
    walls = tank_walls(tank_lo, tank_hi, dx, layers, open_top=True)
    return Scene(
        fluid=fluid, boundary=walls, water_level=col_hi[-1], water_height=col_hi[-1],
        tank_lower=tank_lo, tank_upper=tank_hi, wet_lower=tank_lo, wet_upper=col_hi,
        info={"column_width": col_hi[0], "column_height": col_hi[-1], "x_wall": 0.0},
    )
