"""``runout bench`` on the command line."""

from __future__ import annotations

from runout.bench.stability import MAP_STEMS
from runout.cli import build_parser, main


def test_bench_is_a_subcommand_with_its_options():
    args = build_parser().parse_args(["bench", "--quick", "--cases", "ritter", "-o", "x"])
    assert args.quick and args.cases == ["ritter"] and args.output_dir == "x"


def test_bench_runs_one_case(tmp_path, capsys):
    code = main(["bench", "--quick", "--cases", "lake-at-rest", "-o", str(tmp_path),
                 "--repeat", "1", "--no-charts", "--no-stability"])  # fmt: skip
    assert code == 0
    assert (tmp_path / "bench.csv").is_file() and (tmp_path / "bench.nc").is_file()
    assert "4 stable" in capsys.readouterr().out


def test_unknown_case_is_refused(tmp_path, capsys):
    assert main(["bench", "--cases", "nope", "-o", str(tmp_path)]) == 2
    assert "unknown case" in capsys.readouterr().err


def test_bench_writes_charts_and_stability_maps(tmp_path):
    code = main(["bench", "--quick", "--cases", "lake-at-rest", "impact-linear-wall",
                 "-o", str(tmp_path), "--repeat", "1"])  # fmt: skip
    assert code == 0
    names = {p.name for p in tmp_path.iterdir()}
    for stem in ("work_precision_lake-at-rest", "work_precision_impact-linear-wall", "dem_dt",
                 *MAP_STEMS):  # fmt: skip
        assert {f"{stem}.png", f"{stem}.svg"} <= names
    for stem in ("bench", *MAP_STEMS):
        assert {f"{stem}.csv", f"{stem}.nc"} <= names
    page = (tmp_path / "benchmarks.md").read_text(encoding="utf-8")
    for stem in MAP_STEMS:  # every map has its line and its figure in the report
        assert f"- {stem}: " in page and f"![{stem}]({stem}.png)" in page
