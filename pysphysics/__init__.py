"""pysphysics: weakly-compressible SPH for free-surface hydrodynamics."""

__version__ = "0.1.0"
