"""ParaView view of still water (cases/still_water_2d.toml): the hydrostatic pressure field.

    pvpython paraview/still_water_2d.py [RUNDIR] [--time T] [--screenshot PNG]
    xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" pvpython paraview/still_water_2d.py ...

RUNDIR defaults to runs/still_water_2d (relative to the current directory); every option of
paraview/pysphysics_view.py applies. The second line is for a machine without a display:
Debian's pvpython needs an X server even with --force-offscreen-rendering (docs/paraview.md).
Run `pysphysics surface RUNDIR` first to see the free surface.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from pysphysics_view import main  # noqa: E402  (after the sys.path line)

if __name__ == "__main__":
    main(defaults={
        "run_dir": os.path.join("runs", "still_water_2d"),
        "field": "Pressure",
        "time": None,
        "size": (1400, 900),
    })
