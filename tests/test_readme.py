"""The README's own-DEM example is a debris-flow scene that says what its density is."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from runout import rheology

README = Path(__file__).resolve().parents[1] / "README.md"


def _section(title: str) -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else None]


def _scene() -> dict:
    section = _section("Your own DEM, step by step")
    (block,) = re.findall(r"```toml\n(.*?)```", section, flags=re.S)
    return tomllib.loads("\n".join(line.removeprefix("   ") for line in block.splitlines()))


def test_own_dem_example_is_a_debris_flow_with_an_explicit_density():
    table = dict(_scene()["rheology"])
    model = getattr(rheology, table.pop("model"))
    assert "density" in table, "the example must set its density, not rely on the default"
    built = model(**table)  # a valid model
    assert 1800.0 <= built.density <= 2300.0  # a debris-flow mixture, not snow
    if model is rheology.Voellmy:
        assert 0.05 <= built.friction_coefficient <= 0.3
        assert 100.0 <= built.turbulence_coefficient <= 1000.0  # not snow's 1500-4000


def test_own_dem_example_says_what_density_is_for():
    section = _section("Your own DEM, step by step")
    assert "bulk density" in section
    assert re.search(r"`density`.*pressure", section, flags=re.S)


@pytest.mark.parametrize("key", ["terrain", "release", "rheology", "run"])
def test_own_dem_example_has_the_tables(key):
    assert key in _scene()
