"""The quick validation report: files, section headings, tables and figures."""

import pytest

from validation import report
from validation.report import code_version, markdown_to_html, run_validation


def test_markdown_to_html_tables_and_images():
    html = markdown_to_html("# T\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n![c](x.png)\n"
                            "\n- **bold** and `code` <script>\n")
    assert "<h1>T</h1>" in html and "<td>1</td>" in html and '<img src="x.png"' in html
    assert "<strong>bold</strong>" in html and "<code>code</code>" in html
    assert "<script>" not in html.split("</style>")[1]  # raw HTML is escaped (commonmark)


def test_code_version_finds_the_working_directory_checkout(tmp_path, monkeypatch):
    import subprocess

    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "f").write_text("x")
    subprocess.run(["git", "-C", str(tmp_path), "add", "f"], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t",
                    "commit", "-q", "-m", "m"], check=True)
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "HEAD"], check=True,
                          capture_output=True, text=True).stdout.strip()
    monkeypatch.chdir(tmp_path)
    assert code_version()["git"].startswith(head)


def test_a_failing_study_is_a_finding(tmp_path, monkeypatch):
    def boom(rep, quick):
        raise RuntimeError("the study broke")

    for _, name in report.SECTIONS:
        monkeypatch.setattr(report, name, boom if name == "_s7_section" else
                            (lambda rep, quick: rep.add("ok", "")))
    result = run_validation(tmp_path, quick=True)
    assert not result.ok and result.failures[0][0] == "S7 cantilevers"
    text = result.path.read_text()
    assert "## Studies that failed" in text and "the study broke" in text


@pytest.mark.slow
def test_quick_report(tmp_path):
    result = run_validation(tmp_path, quick=True)
    assert result.ok, result.failures
    md = result.path
    assert md == tmp_path / "report.md"
    text = md.read_text()
    for heading in ("## Inputs and code version", "## Targets", "## S7: the four magnetized",
                    "## Mesh convergence", "## The unit cell", "## The paper's studies S1 to S7",
                    "## Differences over 5 % and why"):
        assert heading in text, heading
    assert "FAILED" not in text
    # the quick unit-cell continuum (three separate coarse meshes) converges monotonically
    row = next(line for line in text.splitlines() if line.startswith("| unit-cell continuum"))
    assert "| monotone, order" in row, row
    # ... whose coarse meshes leave the speed ratio unjudged (full mode judges it)
    row = next(line for line in text.splitlines() if line.startswith("| rod >= 1000x"))
    assert "not judged in quick mode" in row, row
    assert "| B (mT) | quantity | rod (continuum-consistent) | continuum FEM |" in text
    assert "rodmag" in text and "git" in text
    html = (tmp_path / "report.html").read_text()
    assert "<table>" in html and "<img" in html
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    for name in ("s7_stiff.png", "convergence_s7.png", "unit_cell.png",
                 "convergence_unit_cell.png"):
        assert name in pngs
        assert (tmp_path / name).stat().st_size > 1000
        pdf = (tmp_path / name).with_suffix(".pdf")  # a print copy beside every picture
        assert pdf.read_bytes()[:5] == b"%PDF-"
