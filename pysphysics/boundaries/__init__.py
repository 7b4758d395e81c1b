"""Boundary models."""

from .dynamic import initial_wall_density, layers_needed

__all__ = ["initial_wall_density", "layers_needed"]
