"""ParaView view of the 2D dam break (cases/dambreak_2d.toml): 4 m x 4 m tank, square view.

    pvpython paraview/dambreak_2d.py [RUNDIR] [--time T] [--screenshot PNG]
    xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" pvpython paraview/dambreak_2d.py ...

RUNDIR defaults to runs/dambreak_2d (relative to the current directory); every option of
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
        "run_dir": os.path.join("runs", "dambreak_2d"),
        "field": "Pressure",
        "time": None,
        "size": (1400, 1200),
    })
