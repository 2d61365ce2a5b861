"""A corpus of bad inputs at the command line: case files, sweep files, paths and flags.

Each must exit 2 with one line on stderr that names the value, write nothing (the output
folder or store stays absent) and lose nothing (what was there is unchanged). Junk TOML
values for every case key (hypothesis) give a ValueError naming the key, nothing else.
"""

import math
import sqlite3

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rodmag.app import cases, cli

DEEP_ARRAY = "a = " + "[" * 3000 + "]" * 3000 + "\n"
DEEP_TABLE = "a = " + "{b = " * 300 + "1" + "}" * 300 + "\n"

# (case file text, a fragment the one-line error must contain)
CASE_CORPUS = [
    ("", "empty"),
    ("# nothing but a comment\n", "empty"),
    ("[lattice]\nt = 'thick'\n", "lattice.t"),
    ("[lattice]\nt = nan\n", "lattice.t"),
    ("[lattice]\nt = inf\n", "lattice.t"),
    ("[lattice]\nt = true\n", "lattice.t"),
    ("[lattice]\nt = [1e-3]\n", "lattice.t"),
    ("[lattice]\nt = {a = 1}\n", "lattice.t"),
    ("[lattice]\nt = 1979-05-27\n", "lattice.t"),
    ("[lattice]\nnx = 0\n", "lattice.nx"),
    ("[lattice]\nnx = -3\n", "lattice.nx"),
    ("[lattice]\nnx = 2.5\n", "lattice.nx"),
    ("[lattice]\nnx = '6'\n", "lattice.nx"),
    ("[lattice]\nnx = 6.0\n", "lattice.nx"),
    ("[lattice]\nny = false\n", "lattice.ny"),
    ("[lattice]\nnx = 10000\nny = 10000\n", "needs about"),
    ("[lattice]\nny = 1000000000\n", "needs about"),
    ("[lattice]\nnx = 9223372036854775807\n", "needs about"),
    ("[lattice]\nelements_per_strut = 0\n", "lattice.elements_per_strut"),
    ("[lattice]\nelements_per_strut = 1000000\n", "needs about"),
    ("[lattice]\nfamily = 'square'\n", "'square'"),
    ("[lattice]\nfamily = 3\n", "lattice.family"),
    ("[lattice]\npreset = 'nope'\n", "'nope'"),
    ("[lattice]\nalpha = 1.0\nalpha_deg = 60\n", "alpha_deg"),
    ("[lattice]\nalpha_deg = 'sixty'\n", "lattice.alpha_deg"),
    ("[lattice]\nalpha_deg = -1e308\n", "alpha"),
    ("[lattice]\nh = -1e-3\n", "h"),
    ("[lattice]\nl = 0\n", "l"),
    ("[lattice]\nt = -1e-3\n", "t"),
    ("[lattice]\nt = 1.0\n", "t"),
    ("[lattice]\ndepth = -1\n", "depth"),
    ("[lattice]\nplacement = 'nowhere'\n", "'nowhere'"),
    ("[lattice]\nrigid_end_length = 'jointy'\n", "lattice.rigid_end_length"),
    ("[lattice]\nwrap = 'yes'\n", "lattice.wrap"),
    ("[lattice]\nwrap = 1\n", "lattice.wrap"),
    ("[lattice]\ntt = 1\n", "'lattice.tt'"),
    ("[lattices]\nt = 1\n", "'lattices'"),
    ("foo = 1\n", "'foo'"),
    ("name = 5\n", "name"),
    ("description = []\n", "description"),
    ("lattice = 5\n", "[lattice] must be a table"),
    ("[[lattice]]\nt = 1e-3\n", "[lattice] must be a table"),
    ("[material]\nshear_modulus = 'soft'\n", "material.shear_modulus"),
    ("[material]\nshear_modulus = -1.0\n", "shear_modulus"),
    ("[material]\nbulk_modulus = nan\n", "material.bulk_modulus"),
    ("[material]\nbulk_modulus = 0\n", "bulk_modulus"),
    ("[magnetization]\npattern = 'spiral'\n", "'spiral'"),
    ("[magnetization]\npattern = 'uniform'\n", "magnetization.vector"),
    ("[magnetization]\npattern = 'axial'\n", "magnetization.magnitude"),
    ("[magnetization]\nvector = [1, 2]\n", "magnetization.vector"),
    ("[magnetization]\nvector = [1, 2, 'x']\n", "magnetization.vector"),
    ("[magnetization]\ninclined_up = 'up'\n", "magnetization.inclined_up"),
    ("[magnetization]\nkinds = ['sideways']\n", "'sideways'"),
    ("[magnetization]\nkinds = 'inclined_up'\n", "magnetization.kinds"),
    ("[magnetization]\nmagnitude = 'big'\n", "magnetization.magnitude"),
    ("[boundary]\nroller = 'wheels'\n", "'wheels'"),
    ("[boundary]\nsides = ['north']\n", "'north'"),
    ("[boundary]\nsides = 'left'\n", "boundary.sides"),
    ("[load]\ntype = 'heat'\n", "'heat'"),
    ("[load]\nB = [0, 0.04]\n", "load.B"),
    ("[load]\nB = '0.04'\n", "load.B"),
    ("[load]\nB = [nan, 0, 0]\n", "load.B"),
    ("[load]\nB = [1e400, 0, 0]\n", "load.B"),
    ("[load]\nsteps = 0\n", "load.steps"),
    ("[load]\nsteps = 1.5\n", "load.steps"),
    ("[load]\nstrain = '10%'\n", "load.strain"),
    ("[load]\nmagnetic_model = 'dipole'\n", "'dipole'"),
    ("[solver]\nrtol = 'tight'\n", "solver.rtol"),
    ("[solver]\nrtol = -1.0\n", "rtol"),
    ("[solver]\nmax_iterations = 0\n", "solver.max_iterations"),
    ("[solver]\nmax_step_cuts = -1\n", "solver.max_step_cuts"),
    ("[output]\npng = 'yes'\n", "output.png"),
    ("[output]\ncomponents = ['w']\n", "'w'"),
    ("[lattice\n", "not valid TOML"),
    ("t = = 1\n", "not valid TOML"),
    ("[lattice]\nt = 1\nt = 2\n", "not valid TOML"),
    ("[lattice]\nt = 1e-3\n[lattice]\nnx = 2\n", "not valid TOML"),
    ("[lattice]\nt = 0x\n", "not valid TOML"),
    ("[lattice]\nname = \"unterminated\n", "not valid TOML"),
    (DEEP_ARRAY, "nested"),
    (DEEP_TABLE, "nested"),
    (b"\xff\xfe\x00[lattice]".decode("latin-1"), "not valid TOML"),
]

EV = "[sweep]\nworkers = 1\n"
P = "[parameters.alpha_deg]\nvalues = [60]\n"
# (sweep file text, a fragment the one-line error must contain)
SWEEP_CORPUS = [
    ("", "no [parameters.NAME] table"),
    ("[sweep]\nevaluator = 'subprocess:run'\n" + P, "'subprocess:run'"),
    ("[sweep]\nevaluator = 'os:system'\n" + P, "'os:system'"),
    ("[sweep]\nevaluator = 'builtins:eval'\n" + P, "'builtins:eval'"),
    ("[sweep]\nevaluator = 'rodmag.app.designs:build_design'\n" + P, "build_design"),
    ("[sweep]\nevaluator = 'nonexistent'\n" + P, "'nonexistent'"),
    ("[sweep]\nevaluator = 5\n" + P, "[sweep].evaluator"),
    ("[sweep]\nmethod = 'sobol'\n" + P, "'sobol'"),
    ("[sweep]\nmethod = 1\n" + P, "[sweep].method"),
    ("[sweep]\nmethod = 'lhs'\nn = '10'\n" + P, "[sweep].n"),
    ("[sweep]\nmethod = 'lhs'\nn = 0\n" + P, "n=0"),
    ("[sweep]\nmethod = 'lhs'\nn = -5\n" + P, "n=-5"),
    ("[sweep]\nmethod = 'lhs'\n" + P, "needs n"),
    ("[sweep]\nmethod = 'grid'\nn = 5\n" + P, "n=5"),
    ("[sweep]\nmethod = 'lhs'\nn = 1000000000\n" + P, "1000000000 points needs about"),
    ("[sweep]\nmethod = 'random'\nn = 9223372036854775807\n" + P, "needs about"),
    ("".join(f"[parameters.{k}]\nlow = 0.1\nhigh = 1.0\nnum = 1000\n"
             for k in ("t", "h", "l")), "1000000000 points needs about"),
    ("[sweep]\nseed = 1.5\n" + P, "[sweep].seed"),
    ("[sweep]\nseed = 'a'\n" + P, "[sweep].seed"),
    ("[sweep]\nworkers = 0\n" + P, "workers"),
    ("[sweep]\nworkers = 'two'\n" + P, "[sweep].workers"),
    ("[sweep]\ntimeout = -1\n" + P, "timeout"),
    ("[sweep]\ntimeout = '1s'\n" + P, "[sweep].timeout"),
    ("[sweep]\ntimeout = nan\n" + P, "timeout"),
    ("[sweep]\ntimeout = 0\n" + P, "timeout"),
    ("[sweep]\nretry_failed = 'yes'\n" + P, "[sweep].retry_failed"),
    ("[sweep]\noutputs = ['poisson']\n" + P, "'poisson'"),
    ("[sweep]\noutputs = 'poisson_ratio'\n" + P, "[sweep].outputs"),
    ("[sweep]\noutputs = [1]\n" + P, "[sweep].outputs"),
    ("[sweep]\nstore = 5\n" + P, "[sweep].store"),
    ("[sweep]\nmethd = 'grid'\n" + P, "'methd'"),
    ("sweep = 5\n" + P, "sweep must be a table, got 5"),
    ("color = 'red'\n" + P, "'color'"),
    ("name = 5\n" + P, "name"),
    ("[parameters]\nx = 5\n", "'x'"),
    ("parameters = 5\n", "parameters"),
    ("[parameters.alpah_deg]\nvalues = [60]\n", "'alpah_deg'"),
    ("[parameters.alpha_deg]\nvalues = []\n", "must not be empty"),
    ("[parameters.alpha_deg]\nvalues = 'abc'\n", "[parameters.alpha_deg].values"),
    ("[parameters.alpha_deg]\nvalue = [60]\n", "'value'"),
    ("[parameters.t]\nlow = 'a'\nhigh = 1\n", "[parameters.t].low"),
    ("[parameters.t]\nlow = 1\nhigh = 0\nnum = 2\n", "low=1.0, high=0.0"),
    ("[parameters.t]\nlow = nan\nhigh = 1\nnum = 2\n", "nan"),
    ("[parameters.t]\nlow = 0\nhigh = inf\nnum = 2\n", "inf"),
    ("[parameters.t]\nlow = 0\nhigh = 1\n", "needs num"),
    ("[parameters.t]\nlow = 0\nhigh = 1\nnum = 0\n", "num must be an int >= 1, got 0"),
    ("[parameters.t]\nlow = 0\nhigh = 1\nnum = 2.5\n", "[parameters.t].num"),
    ("[parameters.t]\nlow = -1\nhigh = 1\nnum = 2\nlog = true\n", "low=-1.0"),
    ("[parameters.t]\nlow = 1\nhigh = 2\nnum = 2\nlog = 'yes'\n", "[parameters.t].log"),
    ("[parameters.nx]\nlow = 0.5\nhigh = 4\nnum = 2\ninteger = true\n", "low=0.5"),
    ("[parameters.alpha_deg]\nvalues = [60]\nchoices = [50]\n", "values or choices"),
    ("[parameters.alpha_deg]\nvalues = [60]\nlow = 1\nhigh = 2\n", "not both"),
    (P + "[fixed]\nnxx = 2\n", "'nxx'"),
    (P + "[fixed]\nalpha_deg = 50\n", "both fixed and swept"),
    (P + "fixed = 5\n", "fixed"),
    ("[sweep\n" + P, "not valid TOML"),
    ("[sweep]\nmethod = 'grid'\nmethod = 'lhs'\n" + P, "not valid TOML"),
    (DEEP_ARRAY, "nested"),
    (DEEP_TABLE, "nested"),
    ("\x00\x01binary", "not valid TOML"),
]


#: the first-run notices of rodmag.app.warmup (informational, printed once per cold cache)
_NOTICES = ("compiling kernels (first run only)", "kernels compiled in ", "kernels loaded in ")


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(_NOTICES)]
    assert len(lines) == 1, f"expected one line on stderr, got {err!r}"
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("text, fragment", CASE_CORPUS, ids=range(len(CASE_CORPUS)))
def test_bad_case_file(tmp_path, capsys, text, fragment):
    case = tmp_path / "case.toml"
    case.write_text(text, encoding="latin-1")
    out = tmp_path / "out"
    assert cli.main(["solve", str(case), "--out", str(out)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("rodmag solve: error: ") and fragment in line, line
    assert not out.exists() or not any(out.iterdir())  # nothing written


@pytest.mark.parametrize("text, fragment", SWEEP_CORPUS, ids=range(len(SWEEP_CORPUS)))
def test_bad_sweep_file(tmp_path, capsys, text, fragment):
    f = tmp_path / "s.toml"
    f.write_text(text, encoding="latin-1")
    store = tmp_path / "s.sqlite"
    assert cli.main(["sweep", str(f), "--out", str(store), "--no-progress"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("rodmag sweep: error: ") and fragment in line, line
    assert not store.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


# ------------------------------------------------------------------ paths and flags
SMALL_CASE = "[lattice]\nnx = 1\nny = 1\nelements_per_strut = 1\n[output]\npng = false\n"


def _store(tmp_path):
    return tmp_path / "s.sqlite"


def _setup(kind, tmp_path):
    """Prepare a bad situation; returns (argv, fragment, the paths that must stay as they
    are: {path: bytes or None for absent})."""
    case = tmp_path / "case.toml"
    case.write_text(SMALL_CASE)
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text("[sweep]\nworkers = 1\n[parameters.t]\nvalues = [1e-3]\n"
                          "[fixed]\nnx = 1\nny = 1\nelements_per_strut = 1\n")
    out = tmp_path / "out"
    outside = tmp_path / "outside.txt"
    outside.write_text("precious")
    store = _store(tmp_path)
    if kind == "case is a folder":
        (tmp_path / "dir.toml").mkdir()
        return ["solve", str(tmp_path / "dir.toml"), "--out", str(out)], "is a folder", {}
    if kind == "case missing":
        return ["solve", str(tmp_path / "nope.toml"), "--out", str(out)], "nope.toml", {}
    if kind == "out is a file":
        return ["solve", str(case), "--out", str(outside)], "not a folder", {}
    if kind == "out under a file":
        return (["solve", str(case), "--out", str(outside / "sub")], "is a file, not a folder",
                {})
    if kind == "out is a symlink":
        (tmp_path / "real").mkdir()
        out.symlink_to(tmp_path / "real")
        return ["solve", str(case), "--out", str(out)], "is a symlink", {}
    if kind == "summary symlink outside":
        out.mkdir()
        (out / "summary.json").symlink_to(outside)
        return ["solve", str(case), "--out", str(out), "--force"], "outside the output folder", {}
    if kind == "vtu symlink outside":
        out.mkdir()
        (out / "result.vtu").symlink_to(outside)
        return ["solve", str(case), "--out", str(out)], "result.vtu", {}
    if kind == "summary exists":
        out.mkdir()
        (out / "summary.json").write_text('{"earlier": true}')
        return ["solve", str(case), "--out", str(out)], "--force", {}
    if kind == "summary is a folder":
        (out / "summary.json").mkdir(parents=True)
        return ["solve", str(case), "--out", str(out), "--force"], "is a folder", {}
    if kind == "sweep file is a folder":
        (tmp_path / "d.toml").mkdir()
        return ["sweep", str(tmp_path / "d.toml"), "--out", str(store)], "is a folder", {}
    if kind == "sweep file missing":
        return ["sweep", str(tmp_path / "nope.toml"), "--out", str(store)], "nope.toml", {}
    if kind == "store is text":
        store.write_text("id,status\n1,ok\n")
        return ["sweep", str(sweep_file), "--out", str(store)], "not a rodmag sweep store", {}
    if kind == "store is a folder":
        store.mkdir()
        return ["sweep", str(sweep_file), "--out", str(store)], "not a rodmag sweep store", {}
    if kind == "store has other tables":
        con = sqlite3.connect(store)
        con.execute("CREATE TABLE accounts (name, balance)")
        con.commit()
        con.close()
        return ["sweep", str(sweep_file), "--out", str(store)], "other tables", {}
    if kind == "store truncated":
        from rodmag.app.sweep import sweep
        from tests.app._evaluators import double

        sweep(double, [{"x": x} for x in range(40)], store=store, workers=1, progress=False)
        store.write_bytes(store.read_bytes()[:1500])
        return ["sweep", str(sweep_file), "--out", str(store), "--resume"], "not a rodmag", {}
    if kind == "store folder missing":
        return (["sweep", str(sweep_file), "--out", str(tmp_path / "no" / "s.sqlite")],
                "does not exist", {})
    if kind == "store holds designs":
        from rodmag.app.sweep import sweep
        from tests.app._evaluators import double

        sweep(double, [{"x": 1}], store=store, workers=1, progress=False)
        return ["sweep", str(sweep_file), "--out", str(store)], "--resume", {}
    if kind == "workers 0":
        return ["sweep", str(sweep_file), "--out", str(store), "--workers", "0"], "--workers", {}
    if kind == "cantilever elements 0":
        return ["cantilever", "--elements", "0", "--out", str(out)], "--elements", {}
    if kind == "cantilever load nan":
        return ["cantilever", "--load", "nan", "--out", str(out)], "--load", {}
    if kind == "demo out is a file":
        return ["demo", "--out", str(outside)], "not a folder", {}
    if kind == "validate out is a file":
        return ["validate", "--out", str(outside)], "not a folder", {}
    if kind == "case too large for max-memory":
        return (["solve", str(case), "--out", str(out), "--max-memory", "1e-6"],
                "max_memory limit", {})
    raise AssertionError(kind)


PATH_CORPUS = [
    "case is a folder", "case missing", "out is a file", "out under a file",
    "out is a symlink", "summary symlink outside", "vtu symlink outside", "summary exists",
    "summary is a folder", "sweep file is a folder", "sweep file missing", "store is text",
    "store is a folder", "store has other tables", "store truncated", "store folder missing",
    "store holds designs", "workers 0", "cantilever elements 0", "cantilever load nan",
    "demo out is a file", "validate out is a file", "case too large for max-memory",
]


def _snapshot(root):
    """Every path under root with its bytes (symlinks by their target), to see that nothing
    was written or lost."""
    snap = {}
    for p in sorted(root.rglob("*")):
        if p.is_symlink():
            snap[p] = ("link", str(p.readlink()))
        elif p.is_file():
            snap[p] = p.read_bytes()
        else:
            snap[p] = "dir"
    return snap


@pytest.mark.parametrize("kind", PATH_CORPUS)
def test_bad_path_or_flag(tmp_path, capsys, kind):
    argv, fragment, _ = _setup(kind, tmp_path)
    capsys.readouterr()
    before = _snapshot(tmp_path)
    assert cli.main([*argv, "--no-progress"] if argv[0] == "sweep" else argv) == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith(f"rodmag {argv[0]}: error: ") and fragment in line, line
    assert _snapshot(tmp_path) == before  # nothing written, nothing lost


@pytest.mark.parametrize("argv", [["solve", "c.toml", "--out", "o", "--max-memory", "-1"],
                                  ["solve", "c.toml", "--out", "o", "--max-memory", "lots"],
                                  ["sweep", "s.toml", "--workers", "two"]])
def test_bad_flag_values_are_usage_errors(tmp_path, capsys, argv, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2 and "Traceback" not in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_corpus_size():
    n = len(CASE_CORPUS) + len(SWEEP_CORPUS) + len(PATH_CORPUS) + 3
    assert n >= 120, n


# ------------------------------------------------------------------ junk values for every key
_junk = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**63 - 1)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner,
                                                                 max_size=3),
    max_leaves=6)
_KEYS = [(t, k) for t in cases.SCHEMA for k in cases.SCHEMA[t]]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(_KEYS), value=_junk)
def test_junk_values_for_case_keys_are_valid_or_named(key, value):
    table, name = key
    raw = {name: value} if table == "" else {table: {name: value}}
    if value is None:  # TOML has no null
        return
    try:
        spec = cases.load_case(raw)
    except ValueError as exc:
        msg = str(exc)
        where = name if table == "" else f"{table}.{name}"
        assert where in msg or f"[{table}]" in msg or name in msg, msg
        return
    got = spec.config[table][name]
    if isinstance(got, float):
        assert math.isfinite(got)
