"""A DEM from a file: run it, then export the peak fields (GeoTIFF with the geo extra)."""

from pathlib import Path

import runout
from runout.scene.export import export_rasters

here = Path(__file__).resolve().parent
result = runout.run(here / "dem_file.toml", here / "out" / "dem_file.nc")
try:
    import rasterio  # noqa: F401

    fmt = "tif"
except ImportError:
    fmt = "asc"
for path in export_rasters(result, here / "out", stem="dem_file_", fmt=fmt):
    print("wrote", path)
