"""Wavemakers: the paddle motion a wave-tank case asks for, from wavemaker theory.

Beside the paddle motions of :mod:`pysphysics.boundaries.motion` (what moves the particles), this
room holds the theory that chooses the motion: the stroke for a target wave height from the Biesel
transfer functions, the flap's angle for a stroke, and the second-order signal of Schäffer (1996)
that suppresses the spurious free second harmonic (:mod:`pysphysics.waves`).
"""

from __future__ import annotations

import math

from ..waves import (flap_angle_amplitude, second_order_paddle, stroke_for_height,
                     transfer_function, wavenumber)
from ..registry import Method, Registry
from .motion import Flap, Piston, RegularSignal, TabulatedSignal

#: The paddles (``wavemaker.paddle``). ``data["file_unit"]``: what one unit of a motion file's
#: value column is (m of displacement for a piston, degrees of rotation for a flap, in rad).
PADDLES = Registry("wavemaker.paddle", "kind of wavemaker", "piston", [
    Method("piston", "a vertical plate translating along x", data={"file_unit": 1.0}),
    Method("flap", "a plate rotating about a hinge at or below the bed (hinge_depth)",
           data={"file_unit": math.pi / 180.0}),
])


def wavemaker(case) -> tuple[object, dict]:
    """The paddle motion of a wave-tank case and the wave it aims at (linear theory)."""
    wm, tank, g = case.wavemaker, case.wavetank, case.fluid.gravity
    depth, d = tank.depth, wm.hinge_depth
    info = {"paddle": wm.paddle, "motion": wm.motion}
    if wm.motion == "file":
        signal = TabulatedSignal.read(case.path(wm.file), PADDLES[wm.paddle].data["file_unit"])
    else:
        k = float(wavenumber(wm.period, depth, g))
        kh = k * depth
        ratio = float(transfer_function(kh, wm.paddle, d / depth))
        stroke = wm.stroke if wm.stroke > 0 else float(
            stroke_for_height(wm.wave_height, wm.period, depth, wm.paddle, d, g))
        height = wm.wave_height if wm.wave_height > 0 else stroke * ratio
        second = 0j  # still-water-level X2 = Re{second e^(-2 i w t)}, m
        if wm.order == 2:
            second = second_order_paddle(height, wm.period, depth, wm.paddle, d, g).x2
        if wm.paddle == "piston":
            amplitude, second_angle = 0.5 * stroke, second
        else:  # a flap turns by X / (h + d); the O(theta^3) of tan is third order
            amplitude = float(flap_angle_amplitude(stroke, depth, d))
            second_angle = second / (depth + d)
        signal = RegularSignal(amplitude, wm.period, wm.ramp_periods * wm.period,
                               second_angle.imag, second_angle.real)
        info.update(period=wm.period, kh=kh, wavelength=2 * math.pi / k, stroke=stroke,
                    target_height=height, transfer_function=ratio,
                    second_order_amplitude=abs(second),
                    amplitude=amplitude)
    if wm.paddle == "piston":
        motion = Piston(signal)
        retreat = max(0.0, -signal.extent[0])
    else:
        motion = Flap(signal, hinge_x=0.0, hinge_z=-d)
        retreat = (tank.tank_height + d) * math.sin(max(abs(a) for a in signal.extent))
    info["paddle_retreat"] = retreat
    return motion, info
