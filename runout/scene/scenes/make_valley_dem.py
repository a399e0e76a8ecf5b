"""Make the small DEM of the `dem_file` example (run once; the files are committed).

A hillslope falling to the north-east with a gully, smooth random roughness, a valley
floor in the north-east, and no data outside the catchment, written as an ESRI ASCII
grid with an XLLCORNER header (like most DEMs from survey offices), plus the release
polygon as GeoJSON.
"""

import json
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter

CELL = 5.0
NCOLS, NROWS = 120, 90
XLLCORNER, YLLCORNER = 612_000.0, 5_189_000.0


def main(folder: Path) -> None:
    x = (np.arange(NCOLS) + 0.5) * CELL
    y = (np.arange(NROWS) + 0.5) * CELL  # south first
    xx, yy = np.meshgrid(x, y)
    along = (xx + yy) / np.sqrt(2.0)  # distance towards the north-east
    across = (yy - xx) / np.sqrt(2.0)
    z = 420.0 - 0.55 * along + 0.0004 * along**2  # a concave slope
    z -= 12.0 * np.exp(-((across / 25.0) ** 2))  # the gully
    z += 0.002 * across**2  # flanks
    floor = 95.0 - 0.03 * along
    z = 0.5 * (z + floor + np.sqrt((z - floor) ** 2 + 4.0))
    rng = np.random.default_rng(5)
    z += gaussian_filter(rng.normal(0.0, 1.0, z.shape), 3.0) * 4.0
    inside = np.hypot((xx - 300.0) / 330.0, (yy - 225.0) / 255.0) < 1.0
    z = np.where(inside, np.round(z, 2), -9999.0)
    header = (
        f"ncols        {NCOLS}\nnrows        {NROWS}\n"
        f"xllcorner    {XLLCORNER:.1f}\nyllcorner    {YLLCORNER:.1f}\n"
        f"cellsize     {CELL:.1f}\nNODATA_value  -9999\n"
    )
    rows = "\n".join(" ".join(f"{v:.2f}" for v in row) for row in np.flipud(z))
    (folder / "valley_dem.asc").write_text(header + rows + "\n")
    release = [[120.0, 140.0], [170.0, 110.0], [195.0, 150.0], [150.0, 190.0], [115.0, 175.0]]
    ring = [[XLLCORNER + px, YLLCORNER + py] for px, py in release]
    feature = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"name": "release", "thickness_m": 1.5},
                "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
            }
        ],
    }
    (folder / "valley_release.geojson").write_text(json.dumps(feature, indent=1) + "\n")


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    main(here)
    main(here.parent / "runout" / "scene" / "scenes")
