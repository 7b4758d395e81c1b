"""ParaView view of the piston wave flume (cases/wavetank_piston.toml):
a long, shallow tank, wide view.

    pvpython paraview/wavetank_piston.py [RUNDIR] [--time T] [--screenshot PNG]
    xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" pvpython paraview/wavetank_piston.py ...

RUNDIR defaults to runs/wavetank_piston (relative to the current directory); every option of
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
        "run_dir": os.path.join("runs", "wavetank_piston"),
        "field": "Pressure",
        "time": None,
        "size": (2000, 500),
        "point_size": 2.0,
    })
