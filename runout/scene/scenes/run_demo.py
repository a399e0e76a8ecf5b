"""The demo from Python: run the scene, map the peak thickness, export rasters for GIS."""

from pathlib import Path

import runout
from runout.scene.export import export_rasters
from runout.scene.maps import plot_map

here = Path(__file__).resolve().parent
result = runout.run(here / "demo.toml", here / "out" / "demo.nc", progress=True)
print(
    f"runout length {result.attrs['summary_runout_length']:.0f} m, "
    f"travel angle {result.attrs['summary_travel_angle']:.1f}°"
)
plot_map(result, "flow__thickness_max", path=here / "out" / "demo_peak_thickness.png")
for path in export_rasters(result, here / "out", stem="demo_"):
    print("wrote", path)
