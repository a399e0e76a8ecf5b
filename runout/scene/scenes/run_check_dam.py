"""The check dam: the mass-balance record of a hydrograph-fed run."""

from pathlib import Path

import runout

here = Path(__file__).resolve().parent
result = runout.run(here / "check_dam.toml", here / "out" / "check_dam.nc")
for t in (0.0, 10.0, 30.0, 60.0, float(result["time"][-1])):
    snap = result.sel(time=t, method="nearest")
    print(
        f"t = {float(snap.time):5.1f} s: inflow {float(snap.volume_inflow):6.1f} m³, "
        f"in domain {float(snap.volume_in_domain):6.1f} m³, "
        f"moving {float(snap.volume_moving):6.1f} m³"
    )
beyond = result["deposit__thickness"].where(result["x"] > 202.0).sum() * 1.0
print(f"deposit below the dam: {float(beyond):.1f} m³ (1 m² cells, plan)")
