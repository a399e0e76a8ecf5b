"""The example scenes that ship with the package (``runout examples``).

They live in ``runout/scene/scenes/`` and are copies of the TOML files in the
repository's ``examples/`` folder (a test keeps the two identical).
"""

from __future__ import annotations

import shutil
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = [
    "DEMO",
    "Example",
    "copy_examples",
    "example_path",
    "is_example",
    "list_examples",
    "scene_path",
]

DEMO = "demo"
"""Name of the scene ``runout demo`` runs."""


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


def copy_examples(folder: str | Path) -> list[Path]:
    """Copy the shipped scenes and their data files into ``folder`` (created if needed)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for path in sorted(_folder().iterdir()):
        if path.is_file() and path.suffix in (".toml", ".asc", ".json", ".geojson", ".prj"):
            written.append(Path(shutil.copy2(path, folder / path.name)))
    return written
