"""The speed–accuracy chart: error against wall time, one point per method and setting."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def speed_accuracy_chart(
    rows: Sequence[dict], path: str | Path, *, title: str, error_label: str = "L1 error"
) -> Path:
    """Write a log–log chart of ``row["error"]`` against ``row["wall_time"]``.

    Parameters
    ----------
    rows : sequence of dict
        Each with ``label``, ``wall_time`` (s) and ``error``; rows with a ``series``
        name are drawn as one line per series (a resolution sweep) with a legend
        instead of labelled points.
    path : str or Path
        Image file to write.
    title : str
        Chart title.
    error_label : str
        Label of the error axis.

    Returns
    -------
    Path
        The file written. The chart is drawn on its own
        :class:`~matplotlib.figure.Figure`, without pyplot: the caller's matplotlib
        backend is left as it is.
    """
    from matplotlib.figure import Figure

    # a Figure without pyplot: the caller's backend and pyplot's figures are left alone
    fig = Figure(figsize=(7, 5), layout="constrained")
    ax = fig.subplots()
    series: dict[str, list[dict]] = {}
    for row in rows:
        if "series" in row:
            series.setdefault(row["series"], []).append(row)
            continue
        ax.loglog(row["wall_time"], row["error"], "o")
        ax.annotate(row["label"], (row["wall_time"], row["error"]), textcoords="offset points",
                    xytext=(5, 4), fontsize=8)  # fmt: skip
    for name, members in series.items():
        members = sorted(members, key=lambda r: r["wall_time"])
        ax.loglog([r["wall_time"] for r in members], [r["error"] for r in members], "o-",
                  label=name)  # fmt: skip
    if series:
        ax.legend(fontsize=8)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(error_label)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path
