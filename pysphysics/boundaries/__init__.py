"""Boundary models."""

from .dynamic import initial_wall_density

__all__ = ["initial_wall_density"]
