"""The AvaFrame parabola: peak pressure along the channel's thalweg (y = 0)."""

from pathlib import Path

import runout

here = Path(__file__).resolve().parent
result = runout.run(here / "parabolic_channel.toml", here / "out" / "parabolic_channel.nc")
pressure = result["flow__pressure_max"].sel(y=0.0, method="nearest")
for x in (500.0, 1000.0, 1500.0, 2000.0):
    print(
        f"x = {x:6.0f} m: peak pressure {float(pressure.sel(x=x, method='nearest')) / 1e3:7.2f} kPa"
    )
