"""The USGS flume: the scene as a Python object, edited with dataclasses.replace."""

import dataclasses
from pathlib import Path

import runout
from runout.scene import load_scene

here = Path(__file__).resolve().parent
scene = load_scene(here / "flume.toml")
wetter = dataclasses.replace(
    scene,
    name="flume_wetter",
    rheology=dataclasses.replace(
        scene.rheology, parameters={**scene.rheology.parameters, "friction_coefficient": 0.2}
    ),
)
for s in (scene, wetter):
    result = runout.run(s, here / "out" / f"{s.name}.nc")
    front = float(result["x"].where(result["flow__arrival_time"].notnull()).max())
    print(
        f"{s.name}: front reached x = {front:.1f} m, "
        f"deposit {result.attrs['summary_deposit_volume']:.2f} m³"
    )
