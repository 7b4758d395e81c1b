"""Case generators: geometry primitives and the scenes built from them."""

from .dambreak import dambreak
from .scene import Scene
from .still_water import still_water

GENERATORS = {"dambreak": dambreak, "still_water": still_water}

__all__ = ["GENERATORS", "Scene", "dambreak", "still_water"]
