"""Support radius of each kernel, in units of h (pure data, shared by the kernels and the schema)."""

SUPPORT_RADIUS = {"wendland_c2": 2.0, "cubic_spline": 2.0, "quintic_spline": 3.0}
