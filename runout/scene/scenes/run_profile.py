"""The slope profile: the spline bed the scene runs on, and where the mud stopped."""

from pathlib import Path

import numpy as np

import runout
from runout.scene import BedProfile, load_scene

here = Path(__file__).resolve().parent
scene = load_scene(here / "profile.toml")
p = scene.terrain.profile
bed = BedProfile(p.x, p.z, p.end_conditions, p.end_slopes)  # the same bed the grid samples
for x in (0.0, 150.0, 300.0, 450.0):
    print(
        f"x = {x:5.0f} m: z = {float(bed.elevation(x)):6.1f} m, slope {float(bed.angle(x)):5.1f}°"
    )
result = runout.run(scene, here / "out" / "profile.nc")
deposit = result["deposit__thickness"].sel(y=0.0).values
x = result["x"].values
print(
    f"deposit from x = {x[deposit > 0.01].min():.0f} to {x[deposit > 0.01].max():.0f} m, "
    f"bed length {bed.arc_length(0.0, float(x[deposit > 0.01].max())):.0f} m from the top"
)
print(f"peak thickness {np.nanmax(result['flow__thickness_max'].values):.2f} m")
