"""The command line: main() for every command, with its exit code (0 done, 1 not converged, a
failed study or failed designs, 2 bad input, 3 internal error)."""

import json
from pathlib import Path

import pytest

import rodmag
from rodmag.app import cli

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"rodmag {rodmag.__version__}"


def test_no_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([])
    assert exc.value.code == 2


def test_cantilever_command(tmp_path, capsys):
    code = cli.main(["cantilever", "--load", "1", "--elements", "8", "--out", str(tmp_path)])
    assert code == 0
    assert (tmp_path / "cantilever.png").exists()
    assert "Hard-magnetic cantilever" in capsys.readouterr().out


def test_demo_cantilever_only(tmp_path):
    assert cli.main(["demo", "--cantilever", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "cantilever.png").exists() and not (tmp_path / "s4.png").exists()


def _small_case(tmp_path) -> Path:
    text = (EXAMPLES / "s4_magnetic.toml").read_text()
    text = text.replace("elements_per_strut = 8", "elements_per_strut = 2")
    case = tmp_path / "case.toml"
    case.write_text(text.replace("nx = 6", "nx = 2").replace("ny = 6", "ny = 2"))
    return case


def test_solve_command(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["solve", str(_small_case(tmp_path)), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"]["converged"] is True
    printed = capsys.readouterr().out
    assert "right_mean_ux" in printed
    # every printed length carries its unit; ratios and the load factor none
    lines = dict(line.split(": ", 1) for line in printed.splitlines() if ": " in line)
    assert lines["right_mean_ux"].endswith(" m") and lines["max_uy"].endswith(" m")
    assert not lines["load_factor"].endswith(" m")
    # the summary defines every final value it reports, with a unit
    for key, value in summary["final"].items():
        if isinstance(value, float):
            assert summary["definitions"][key].rpartition(", ")[2], key
    # kernels were warm: no compile time, and none printed
    assert summary["status"]["compile_time"] == 0.0 and "compile_time" not in lines


def test_solve_command_prints_compile_time_apart(tmp_path, capsys, monkeypatch):
    """Kernels compiled during the solve itself (a path the warm-up never ran) are reported
    on their own line, apart from the solve's wall time."""
    real = cli.run_case

    def compiled(*a, **k):
        summary = real(*a, **k)
        summary["status"]["compile_time"] = 4.5
        return summary

    monkeypatch.setattr(cli, "run_case", compiled)
    assert cli.main(["solve", str(_small_case(tmp_path)), "--out", str(tmp_path / "o")]) == 0
    printed = capsys.readouterr().out
    line = next(x for x in printed.splitlines() if x.startswith("compile_time:"))
    assert line.startswith("compile_time: 4.5 s") and "not in wall_time" in line


def test_solve_not_converged_exits_1(tmp_path):
    case = _small_case(tmp_path)
    case.write_text(case.read_text() + "\n[solver]\nmax_iterations = 1\nmax_step_cuts = 0\n")
    assert cli.main(["solve", str(case), "--out", str(tmp_path / "o")]) == 1


def test_solve_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[lattice]\nt = 'thick'\n")
    assert cli.main(["solve", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "lattice.t" in err and "'thick'" in err
    assert cli.main(["solve", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2


def test_sweep_command_uses_the_design_evaluator(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nmethod = "grid"\nworkers = 1\n'
                     '[parameters.t]\nvalues = [0.8e-3, 1.0e-3]\n'
                     '[fixed]\nnx = 1\nny = 1\nelements_per_strut = 1\n')
    store = tmp_path / "s.sqlite"
    assert cli.main(["sweep", str(sweep), "--out", str(store), "--no-progress"]) == 0
    from rodmag.app.sweep import read_store

    df = read_store(store).to_dataframe()
    assert len(df) == 2 and set(df["status"]) == {"ok"}


def test_sweep_bad_file_exits_2(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text("[sweep]\nmethod = 'spiral'\n[parameters.t]\nvalues = [1e-3]\n")
    assert cli.main(["sweep", str(sweep), "--out", str(tmp_path / "x.sqlite")]) == 2


def test_validate_exit_code_follows_failures(tmp_path, monkeypatch):
    from validation import report

    def fake(out_dir, quick=False):
        return report.ValidationReport(Path(out_dir) / "report.md", Path(out_dir) / "r.html",
                                       failures=(("S7", "RuntimeError: boom"),))

    monkeypatch.setattr(report, "run_validation", fake)
    assert cli.main(["validate", "--out", str(tmp_path)]) == 1
    monkeypatch.setattr(report, "run_validation",
                        lambda out_dir, quick=False: report.ValidationReport(
                            Path(out_dir) / "report.md", Path(out_dir) / "r.html"))
    assert cli.main(["validate", "--out", str(tmp_path), "--quick"]) == 0


def test_internal_error_is_one_line_exit_3_traceback_only_with_debug(tmp_path, capsys,
                                                                     monkeypatch):
    def boom(*args, **kwargs):
        raise KeyError("unexpected")

    monkeypatch.setattr(cli, "run_case", boom)
    case = _small_case(tmp_path)
    monkeypatch.delenv("RODMAG_DEBUG", raising=False)
    assert cli.main(["solve", str(case), "--out", str(tmp_path / "o")]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "please report" in err and "KeyError" in err
    assert "Traceback" not in err
    monkeypatch.setenv("RODMAG_DEBUG", "1")
    assert cli.main(["solve", str(case), "--out", str(tmp_path / "o")]) == 3
    assert "Traceback" in capsys.readouterr().err


def test_help_documents_the_exit_codes(capsys):
    for argv in (["--help"], ["solve", "--help"], ["sweep", "--help"]):
        with pytest.raises(SystemExit):
            cli.main(argv)
        out = capsys.readouterr().out
        assert "exit codes:" in out and "3  internal error" in out
    assert "RODMAG_DEBUG" in cli.__doc__ and "internal error" in cli.__doc__


def test_existing_results_need_force(tmp_path, capsys):
    out = tmp_path / "out"
    case = _small_case(tmp_path)
    assert cli.main(["solve", str(case), "--out", str(out)]) == 0
    first = (out / "summary.json").read_bytes()
    assert cli.main(["solve", str(case), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "summary.json").read_bytes() == first  # nothing lost
    assert cli.main(["solve", str(case), "--out", str(out), "--force"]) == 0
