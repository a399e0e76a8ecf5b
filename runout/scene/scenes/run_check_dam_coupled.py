"""The check dam as a DEM zone: the coupled run against the continuum alone.

Runs check_dam_coupled.toml twice (with its zone, and with ``dem.enabled=false``, where
the dam is part of the terrain), and prints the volume held above the dam, the volume
that passed it, and the force on the dam over time.
"""

from pathlib import Path

import numpy as np

import runout

here = Path(__file__).resolve().parent
out = here / "out"
coupled = runout.run(here / "check_dam_coupled.toml", out / "check_dam_coupled.nc")
alone = runout.run(
    here / "check_dam_coupled.toml",
    out / "check_dam_continuum.nc",
    overrides=["dem.enabled=false"],
)
for name, result in (("coupled", coupled), ("continuum only", alone)):
    deposit = result["deposit__thickness"].fillna(0.0)
    area = float(result.attrs.get("summary_deposit_area", np.nan))
    above = float(deposit.where(result["x"] < 200.0, 0.0).sum())  # 1 m² cells
    below = float(deposit.where(result["x"] >= 200.0, 0.0).sum())
    print(
        f"{name:15s} deposit above the dam {above:6.1f} m³, below it {below:6.1f} m³ "
        f"(area {area:.0f} m²)"
    )
if "structure__force" in coupled:
    force = coupled["structure__force"].isel(structure=0)
    for t in coupled["time"].values[::5]:
        fx = float(force.sel(time=t, axis="x"))
        print(f"t = {t:5.1f} s: mean force on the dam along the flow {fx / 1e3:8.1f} kN")
