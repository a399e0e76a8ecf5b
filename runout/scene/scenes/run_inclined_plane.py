"""A friction sweep on the inclined plane: the travel angle follows the friction angle."""

from pathlib import Path

import runout

here = Path(__file__).resolve().parent
for angle in (15.0, 20.0, 25.0):
    result = runout.run(
        here / "inclined_plane.toml",
        here / "out" / f"plane_{angle:g}.nc",
        overrides=[f"rheology.friction_angle={angle}"],
    )
    a = result.attrs
    print(
        f"friction {angle:4.1f}°: runout {a['summary_runout_length']:6.1f} m, "
        f"travel angle {a['summary_travel_angle']:4.1f}°"
    )
