# Documentation site: `mkdocs build --strict` (tests/test_docs.py) or `mkdocs serve` to browse it.
# Only files under docs/ are part of the site; the exercises live in training/ and are named by
# path in docs/training.md.
site_name: pysphysics
site_description: Weakly-compressible SPH for free-surface flows, in Python and numba
docs_dir: docs
theme:
  name: readthedocs
strict: true
use_directory_urls: false
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Training: training.md
  - User guide:
      - Case file reference: case_reference.md
      - Wave tanks: waves.md
      - Moving tanks and floating bodies: bodies.md
      - 3D and SPHERIC Benchmark 2: spheric.md
      - Speed/accuracy studies: study.md
      - Post-processing: postprocessing.md
      - ParaView: paraview.md
      - Reliability: reliability.md
      - Several processes and machines (MPI): parallel.md
      - NVIDIA GPUs (the cuda backend): gpu.md
  - Validation: validation.md
  - Performance: performance.md
  - Theory:
      - Equation of state: theory/equation_of_state.md
      - Kernels: theory/kernels.md
      - Continuity: theory/continuity.md
      - Momentum: theory/momentum.md
      - Viscosity: theory/viscosity.md
      - Density diffusion: theory/density_diffusion.md
      - Boundaries: theory/boundaries.md
      - Time integration: theory/time_integration.md
      - Time step: theory/time_step.md
  - Developer guide: developer_guide.md
