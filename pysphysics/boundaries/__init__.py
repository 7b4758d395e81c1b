"""Boundaries: wall models (dynamic boundary particles, mDBC), paddle motions and wavemaker
theory, the damping zone. They depend on the core's primitives (kernels, cell lists, the linear
solver), never on the scheme."""
