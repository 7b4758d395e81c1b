"""The wall models a case chooses by name (``boundaries.model``): one registry entry each.

- ``dynamic``: dynamic boundary particles (Crespo, Gomez-Gesteira & Dalrymple 2007, CMC 5, 173).
  Wall particles obey the continuity equation and the equation of state like fluid particles but
  do not move: as fluid approaches a wall, the wall particles' density and pressure rise and push
  it back. Their density evolves in the pair loop (the walls' continuity gather,
  ``scheme.wall_continuity_rates``) and the integrators; they start from the hydrostatic density
  of the water next to them (:func:`pysphysics.assemble.initial_wall_density`).
- ``mdbc``: modified dynamic boundaries (English et al. 2022,
  :class:`pysphysics.boundaries.mdbc.ModifiedDynamicBoundary`): before each rate evaluation the
  wall density is a linear fit of the fluid at each wall particle's mirror point, and the pair
  loop skips the walls' gather. Static box walls, sloping beds (the wave tank's beach and
  obstacle) and moving paddles, whose mirror points move with them.

``data["wall_continuity"]``: whether the wall particles integrate their own continuity equation
(the pair loop's wall gather is compiled in); ``data["wall_pass"]``: the class whose
``for_scene(...)`` builds the per-step wall pass (None: no pass): its ``apply(particles, cells,
passive)`` before each rate evaluation, its ``follow_lists(particles, cells)`` after each sort.
"""

from __future__ import annotations

from ..registry import Method, Registry
from .mdbc import ModifiedDynamicBoundary

BOUNDARY_MODELS = Registry("boundaries.model", "wall model", "dynamic", [
    Method("dynamic", "dynamic boundary particles (Crespo et al. 2007)",
           data={"wall_continuity": True, "wall_pass": None}),
    Method("mdbc", "modified dynamic boundary conditions (English et al. 2022): wall density from "
           "a linear fit of the fluid at each wall particle's mirror point (box walls, sloping "
           "beds, and moving paddles whose mirror points move with them)",
           data={"wall_continuity": False, "wall_pass": ModifiedDynamicBoundary}),
])
