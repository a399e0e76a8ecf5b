"""``runout bench`` on the command line."""

from __future__ import annotations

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
