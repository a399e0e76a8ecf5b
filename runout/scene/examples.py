"""The example scenes that ship with the package (``runout examples``).

They live in ``runout/scene/scenes/`` with their data files, the Python scripts that
use them and the folder's README: copies of the repository's ``examples/`` folder (a
test keeps the two identical).
"""

from __future__ import annotations

import shutil
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = [
    "DEMO",
    "SHIPPED_SUFFIXES",
    "Example",
    "ExamplesExistError",
    "copy_examples",
    "example_path",
    "is_example",
    "list_examples",
    "scene_path",
    "shipped_files",
]

DEMO = "demo"
"""Name of the scene ``runout demo`` runs."""

SHIPPED_SUFFIXES = (".toml", ".asc", ".json", ".geojson", ".prj", ".py", ".md")
"""What ships next to the scenes: the scenes, their data, the scripts and the README."""


@dataclass(frozen=True)
class Example:
    """A shipped scene: its name (the file stem), description and file."""

    name: str
    description: str
    path: Path


def _folder() -> Path:
    return Path(str(resources.files("runout.scene") / "scenes"))


def list_examples() -> list[Example]:
    """The shipped scenes, the demo first, then by name."""
    out = []
    for path in sorted(_folder().glob("*.toml")):
        with open(path, "rb") as f:
            meta = tomllib.load(f).get("scene", {})
        out.append(Example(path.stem, str(meta.get("description", "")), path))
    return sorted(out, key=lambda e: (e.name != DEMO, e.name))


def example_path(name: str) -> Path:
    """The file of the shipped scene ``name``.

    Raises
    ------
    KeyError
        If there is no such scene (the message lists them).
    """
    path = _folder() / f"{name}.toml"
    if not path.is_file():
        names = ", ".join(e.name for e in list_examples())
        raise KeyError(f"no example scene {name!r}; the examples are: {names}")
    return path


def _is_bare_name(text: str) -> bool:
    """A name such as ``demo``: no folder, no suffix."""
    path = Path(text)
    return len(path.parts) == 1 and not path.suffix and text not in ("", ".", "..")


def scene_path(scene: str | Path) -> Path:
    """The scene file a scene argument names: a file on disk, else a shipped example.

    A file that exists takes precedence: ``scene_path("demo")`` is ``./demo`` when
    there is such a file, and the shipped ``demo`` scene otherwise. Anything else is
    returned as a path (for the caller to report as missing).

    Parameters
    ----------
    scene : str or Path
        A file, or the name of a shipped example (``runout examples`` lists them).

    Returns
    -------
    Path

    Raises
    ------
    KeyError
        For a bare name (no folder, no suffix) that is neither a file nor an example;
        the message lists the examples.
    """
    path = Path(scene)
    if path.is_file() or not _is_bare_name(str(scene)):
        return path
    return example_path(str(scene))


def is_example(path: str | Path) -> bool:
    """Whether ``path`` is one of the shipped scene files (inside the package)."""
    try:
        return Path(path).resolve().parent == _folder().resolve()
    except OSError:  # pragma: no cover - an unreadable path is no example
        return False


def shipped_files() -> list[Path]:
    """Every file that ships with the examples: scenes, data, scripts and the README."""
    return [
        path
        for path in sorted(_folder().iterdir())
        if path.is_file() and path.suffix in SHIPPED_SUFFIXES
    ]


class ExamplesExistError(FileExistsError):
    """``copy_examples`` would overwrite files that differ from the shipped ones.

    Attributes
    ----------
    paths : list of Path
        Those files (nothing was copied).
    """

    def __init__(self, paths: list[Path]):
        self.paths = paths
        names = ", ".join(p.name for p in paths)
        super().__init__(
            f"{len(paths)} file(s) in {paths[0].parent} differ from the shipped examples "
            f"and would be overwritten: {names}"
        )


def copy_examples(folder: str | Path, *, force: bool = False) -> list[Path]:
    """Copy the shipped scenes, their data, the example scripts and the README.

    Parameters
    ----------
    folder : str or Path
        Where to copy them (created if needed).
    force : bool
        Overwrite files of the same names that differ from the shipped ones (edited
        copies, say). Without it such files make the call fail before anything is
        copied; files identical to the shipped ones are left as they are.

    Returns
    -------
    list of Path
        The files written (not those that were already there, identical).

    Raises
    ------
    ExamplesExistError
        Without ``force``, if files in ``folder`` would be overwritten (all are named).
    """
    folder = Path(folder)
    sources = shipped_files()
    targets = [folder / path.name for path in sources]
    identical = {
        target
        for source, target in zip(sources, targets, strict=True)
        if target.is_file() and target.read_bytes() == source.read_bytes()
    }
    clashes = [t for t in targets if t.exists() and t not in identical]
    if clashes and not force:
        raise ExamplesExistError(clashes)
    folder.mkdir(parents=True, exist_ok=True)
    return [
        Path(shutil.copy2(source, target))
        for source, target in zip(sources, targets, strict=True)
        if target not in identical
    ]
