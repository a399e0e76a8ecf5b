"""Speed–accuracy runs and charts.

Small helpers shared by the scripts in ``benchmarks/``: time a run the fair way
(compile first, best of several), measure errors against the exact solutions of
:mod:`runout.depthavg.analytic`, and chart error against wall time.
"""

from runout.bench.chart import speed_accuracy_chart
from runout.bench.timing import Timing, best_of

__all__ = ["Timing", "best_of", "speed_accuracy_chart"]
