"""The check dam as a DEM zone: the coupled run against the continuum alone.

Runs check_dam_coupled.toml twice (with its zone, where the dam is a DEM wall and the
zone's terrain has it carved out, and with ``dem.enabled=false``, where the dam is part
of the terrain), and prints for each the deposit's volume upstream of the dam's upstream
face, on its crest and past it (with what left the domain), then the coupled run's grains
and the force on the dam over time. ``benchmarks/coupling_check_dam.py`` measures the
retention against the geometric storage, the overflow against the ledger and the cost of
each component.
"""

from pathlib import Path

import numpy as np

import runout
from runout.depthavg import bed_surface_area
from runout.scene.runner import prepare

here = Path(__file__).resolve().parent
out = here / "out"
scene = here / "check_dam_coupled.toml"
coupled = runout.run(scene, out / "check_dam_coupled.nc")
alone = runout.run(scene, out / "check_dam_continuum.nc", overrides=["dem.enabled=false"])

FACE, BACK = 199.0, 201.0  # the dam's faces (m): a 2 m crest centred at x = 200
grid = prepare(scene, output=out / "unused.nc").terrain.grid
area = bed_surface_area(grid).reshape(grid.shape)  # deposit thickness × bed area = volume
for name, result in (("coupled", coupled), ("continuum only", alone)):
    volume = result["deposit__thickness"].fillna(0.0) * area
    x = result["x"]
    up = float(volume.where(x < FACE, 0.0).sum())
    crest = float(volume.where((x >= FACE) & (x < BACK), 0.0).sum())
    past = float(volume.where(x >= BACK, 0.0).sum())
    gone = float(result.attrs.get("summary_outflow_volume", 0.0))
    print(
        f"{name:15s} upstream of the dam {up:6.1f} m³, on its crest {crest:5.1f} m³, "
        f"past it {past:5.1f} m³ (+ {gone:.1f} m³ out of the domain)"
    )
if "structure__force" in coupled:
    force = coupled["structure__force"].isel(structure=0)
    grains = coupled["zone__particles"].isel(zone=0)
    for t in coupled["time"].values[::5]:
        fx = float(force.sel(time=t, axis="x"))
        n = int(np.nan_to_num(float(grains.sel(time=t))))
        print(f"t = {t:5.1f} s: {n:6d} grains, mean force on the dam along x {fx / 1e3:8.1f} kN")
