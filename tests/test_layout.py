"""The test tree: every folder of test modules is a package.

Without an ``__init__.py`` pytest imports a folder's test modules under their bare
file names (``test_dem_walls``), which collide with any other module of that name and
make helpers importable only through ``sys.path`` tricks.
"""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_every_test_folder_is_a_package():
    folders = {p.parent for p in TESTS.rglob("test_*.py")}
    missing = sorted(
        str(f.relative_to(TESTS)) for f in folders if not (f / "__init__.py").is_file()
    )
    assert missing == []
