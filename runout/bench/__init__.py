"""Speed–accuracy runs and charts, stability maps: ``runout bench``.

:func:`run_bench` runs the verification cases of the depth-averaged solver and the DEM
over ladders of resolutions and time steps and writes one tidy table (CSV and netCDF),
the work–precision and convergence charts and the stability maps
(:mod:`runout.bench.stability`). Small helpers shared by the scripts in ``benchmarks/``:
time a run the fair way (compile first, best of several) and chart error against wall
time.
"""

from runout.bench.chart import speed_accuracy_chart
from runout.bench.run import run_bench
from runout.bench.timing import Timing, best_of

__all__ = ["Timing", "best_of", "run_bench", "speed_accuracy_chart"]
