"""Results: the snapshots of a run as an xarray Dataset, and a VTK writer for ParaView."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["LAYOUTS", "records_to_dataset", "write_vtk", "write_vtk_series"]

_ATTRS = {
    "position": {"units": "m", "long_name": "particle centre position"},
    "unwrapped_position": {"units": "m", "long_name": "particle centre, periodic images undone"},
    "velocity": {"units": "m s-1", "long_name": "particle velocity"},
    "spin": {"units": "rad s-1", "long_name": "particle angular velocity"},
    "radius": {"units": "m", "long_name": "particle radius"},
    "coordination_number": {"units": "1", "long_name": "number of contacts of the particle"},
    "mean_normal_force": {"units": "N", "long_name": "mean normal contact force on the particle"},
    "wall_force": {"units": "N", "long_name": "force of the particles on the wall at the snapshot"},
    "wall_force_peak": {
        "units": "N",
        "long_name": "largest magnitude of the force of the particles on the wall over the "
        "interval before the snapshot",
    },
    "wall_mean_force": {
        "units": "N",
        "long_name": "force of the particles on the wall, mean over the interval before the "
        "snapshot",
    },
}


_PARTICLE_KEYS = (
    # (variable, record key, per-row shape: "axis", "spin" or scalar)
    ("position", "positions", "axis"),
    ("unwrapped_position", "unwrapped", "axis"),
    ("velocity", "velocities", "axis"),
    ("radius", "radii", ""),
    ("coordination_number", "coordination", ""),
    ("mean_normal_force", "mean_normal_force", ""),
    ("spin", "spins", "spin"),
)
LAYOUTS = ("auto", "wide", "long")


def records_to_dataset(sim, layout: str = "auto"):
    """Build the Dataset of a :class:`~runout.dem.Simulation`'s snapshots.

    Parameters
    ----------
    sim : Simulation
    layout : {"auto", "wide", "long"}
        ``"wide"``: particle variables over ``particle`` × ``time`` (``particle`` holds the
        ids of every particle recorded at least once; NaN where a particle is absent: not
        yet added, or removed). ``"long"``: one row per particle per snapshot along the
        ``record`` dimension, with the coordinates ``particle_id``, ``time`` and
        ``snapshot`` (the snapshot index) along it; the per-snapshot variables (energies,
        wall forces, ``n_particles``) are over ``snapshot``, with the coordinate
        ``snapshot_time``. Its size is the number of particle-snapshots, whatever the
        number of ids ever used. ``"auto"``: wide until a particle has been removed, long
        after.

    Other dimensions: ``axis`` (x, z in 2-D; x, y, z in 3-D), ``spin_axis`` (3-D),
    ``wall``, ``wall_axis``; energy parts are variables ``energy_<part>``.
    """
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    if layout == "auto":
        layout = "long" if sim._removed_any else "wide"
    import xarray as xr

    recs = sim._records
    nt = len(recs)
    dim = sim.dim
    axes = ["x", "z"] if dim == 2 else ["x", "y", "z"]
    nw = len(sim._walls)
    times = np.array([r["time"] for r in recs], dtype=float)
    long = layout == "long"
    t_dim = "snapshot" if long else "time"

    def tail(kind):
        if kind == "axis":
            return (dim,), ("axis",)
        if kind == "spin" and dim == 3:
            return (3,), ("spin_axis",)
        return (), ()

    data = {}
    if long:
        sizes = np.array([r["ids"].size for r in recs], dtype=np.int64)
        for var, key, kind in _PARTICLE_KEYS:
            shape, dims = tail(kind)
            vals = (
                np.concatenate([np.asarray(r[key], float).reshape(-1, *shape) for r in recs])
                if nt
                else np.zeros((0, *shape))
            )
            data[var] = (("record", *dims), vals)
        ids = np.concatenate([r["ids"] for r in recs]) if nt else np.zeros(0, np.int64)
        coords = {
            "particle_id": ("record", ids, {"long_name": "particle id"}),
            "time": (
                "record",
                np.repeat(times, sizes),
                {"units": "s", "long_name": "time", "standard_name": "time"},
            ),
            "snapshot": ("record", np.repeat(np.arange(nt), sizes), {"long_name": "snapshot"}),
            "snapshot_time": (
                "snapshot",
                times,
                {"units": "s", "long_name": "time of the snapshot", "standard_name": "time"},
            ),
        }
    else:
        every = np.unique(np.concatenate([r["ids"] for r in recs])) if nt else np.zeros(0, np.int64)
        where = [np.searchsorted(every, r["ids"]) for r in recs]
        for var, key, kind in _PARTICLE_KEYS:
            shape, dims = tail(kind)
            out = np.full((every.size, nt, *shape), np.nan)
            for t, r in enumerate(recs):
                out[where[t], t] = r[key]
            data[var] = (("particle", "time", *dims), out)
        coords = {
            "particle": ("particle", every, {"long_name": "particle id"}),
            "time": ("time", times, {"units": "s", "long_name": "time", "standard_name": "time"}),
        }
    if nw:
        wf = np.full((nw, nt, dim), np.nan)
        wm = np.full((nw, nt, dim), np.nan)
        for t, r in enumerate(recs):
            k = r["wall_force"].shape[0]
            wf[:k, t] = r["wall_force"]
            wm[:k, t] = r["wall_mean_force"]
        data["wall_force"] = (("wall", t_dim, "wall_axis"), wf)
        data["wall_mean_force"] = (("wall", t_dim, "wall_axis"), wm)
        if all("wall_force_peak" in r for r in recs):
            wp = np.full((nw, nt), np.nan)
            for t, r in enumerate(recs):
                wp[: r["wall_force_peak"].shape[0], t] = r["wall_force_peak"]
            data["wall_force_peak"] = (("wall", t_dim), wp)
    ds = xr.Dataset(
        {k: (v[0], v[1], dict(_ATTRS[k])) for k, v in data.items()},
        coords={**coords, "axis": ("axis", axes)},
    )
    if long:
        ds["n_particles"] = (
            ("snapshot",),
            np.array([r["ids"].size for r in recs], dtype=np.int64),
            {"units": "1", "long_name": "number of particles in the snapshot"},
        )
    if dim == 3:
        ds = ds.assign_coords(spin_axis=("spin_axis", ["x", "y", "z"]))
    if nw:
        ds = ds.assign_coords(
            wall=("wall", np.arange(nw)),
            wall_axis=("wall_axis", axes),
            wall_kind=("wall", [type(w).__name__ for w in sim._walls]),
        )
    for part in recs[0]["energy"] if nt else []:
        if part == "time":
            continue
        name = part if part.startswith("energy_") else f"energy_{part}"
        ds[name] = (
            (t_dim,),
            np.array([r["energy"][part] for r in recs]),
            {"units": "J", "long_name": f"energy: {part.replace('_', ' ')}"},
        )
    ds.attrs.update(
        {
            "title": "runout.dem discrete element simulation",
            "Conventions": "CF-1.8",
            "dimension": dim,
            "layout": layout,
            "source": "runout.dem",
            "spin_convention": "2-D: counter-clockwise positive seen with x right and z up"
            if dim == 2
            else "3-D angular velocity vector",
        }
    )
    return ds


def write_vtk(path, positions, radii, velocities=None, spins=None, *, dim: int = 3) -> Path:
    """Write particles as a legacy ASCII VTK PolyData file (readable by ParaView).

    Points carry the scalars ``radius`` and, when given, the vectors ``velocity`` and
    ``spin``; 2-D points are placed in the x–z plane (y = 0). Use ParaView's Glyph filter
    with ``radius`` as the scale to draw spheres.
    """
    path = Path(path)
    pos = np.asarray(positions, dtype=float)
    n = pos.shape[0]

    def to3(a):
        a = np.asarray(a, dtype=float)
        if dim == 2:
            out = np.zeros((n, 3))
            out[:, 0] = a[:, 0]
            out[:, 2] = a[:, 1]
            return out
        return a.reshape(n, 3)

    p3 = to3(pos)
    lines = [
        "# vtk DataFile Version 3.0",
        "runout.dem particles",
        "ASCII",
        "DATASET POLYDATA",
        f"POINTS {n} double",
    ]
    lines += [f"{a:.17g} {b:.17g} {c:.17g}" for a, b, c in p3]
    lines.append(f"VERTICES {n} {2 * n}")
    lines += [f"1 {i}" for i in range(n)]
    lines.append(f"POINT_DATA {n}")
    lines.append("SCALARS radius double 1")
    lines.append("LOOKUP_TABLE default")
    lines += [f"{r:.17g}" for r in np.asarray(radii, dtype=float)]
    if velocities is not None:
        lines.append("VECTORS velocity double")
        lines += [f"{a:.17g} {b:.17g} {c:.17g}" for a, b, c in to3(velocities)]
    if spins is not None:
        s = np.asarray(spins, dtype=float)
        if dim == 2:
            s3 = np.zeros((n, 3))
            s3[:, 1] = -s
        else:
            s3 = s.reshape(n, 3)
        lines.append("VECTORS spin double")
        lines += [f"{a:.17g} {b:.17g} {c:.17g}" for a, b, c in s3]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_vtk_series(dataset, directory, stem: str = "particles") -> Path:
    """Write every snapshot of a results Dataset as VTK files plus a ParaView ``.pvd`` index."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    dim = int(dataset.attrs.get("dimension", 3))
    entries = []
    long = "record" in dataset.dims
    times = dataset["snapshot_time"].values if long else dataset["time"].values
    snap = dataset["snapshot"].values if long else None
    for t, time in enumerate(times):
        if long:
            keep = snap == t
            sel = {"record": np.flatnonzero(keep)}
            keep = np.ones(int(keep.sum()), dtype=bool)
        else:
            sel = {"time": t}
        pos = dataset["position"].isel(sel).values
        if not long:
            keep = np.all(np.isfinite(pos), axis=1)
        f = write_vtk(
            directory / f"{stem}_{t:05d}.vtk",
            pos[keep],
            dataset["radius"].isel(sel).values[keep],
            dataset["velocity"].isel(sel).values[keep],
            dataset["spin"].isel(sel).values[keep],
            dim=dim,
        )
        entries.append(f'    <DataSet timestep="{time:.17g}" file="{f.name}"/>')
    pvd = directory / f"{stem}.pvd"
    pvd.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
        + "\n".join(entries)
        + "\n  </Collection>\n</VTKFile>\n"
    )
    return pvd
