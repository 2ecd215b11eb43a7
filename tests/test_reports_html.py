"""report.html, the section hook, atomic writes and the ``vexatlab report`` command."""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
from pathlib import Path

import pytest
from click.testing import CliRunner

import reports
from reports import _io
from reports.html import Section, _rebase_links
from tests._synthetic_study import make_study
from vexatlab.cli import main
from vexatlab.refdata import bundled_root, reference_data_record
from vexatlab.refdata.kirsch1994 import read_kirsch1994

LINK = re.compile(r"""\b(?:src|href)=["']([^"']*)["']""")


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    study = make_study(tmp_path_factory.mktemp("html"))
    extra = study / "extra_experiment"
    extra.mkdir()
    (extra / "plot.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (extra / "section.html").write_text(
        '<p>Extra result</p><img src="plot.png"><a href="https://example.org/x">x</a>'
    )
    reports.build_report(study, read_kirsch1994(), sections=[Section("Appendix", "<p>hello</p>")])
    return study


def test_report_references_only_existing_local_files(built: Path) -> None:
    html = (built / "report.html").read_text()
    links = LINK.findall(html)
    local = [u for u in links if not u.startswith(("https://", "http://"))]
    assert "fig7_stiffness_damping.png" in local and "table4_elastic_tendon.tex" in local
    for url in local:
        if url.startswith("#"):  # an in-page link: its target must exist
            assert f'id="{url[1:]}"' in html, url
            continue
        assert (built / url).is_file(), url
    # the only external URL is the one inside the extra fragment's <a>; nothing is fetched
    assert not re.search(r"<(?:script|link)\b", html)
    assert not re.search(r"""src=["']https?:""", html)


def test_report_contents(built: Path) -> None:
    html = (built / "report.html").read_text()
    for text in (
        "Table 4 (elastic tendon)", "Table 5 (rigid tendon)", "Comparison with the paper",
        "ODE solver: step size too small", "no bin with coherence^2 &gt;= 0.67",
        "cat-soleus-fig12", "<th>jobs</th>", "<th>seed</th>", "123.4 s",
        "<b>7</b>-90", "Kirsch et al.",
    ):  # fmt: skip
        assert text in html, text
    assert 'class="out"' in html  # synthetic Hill values are far from the paper's
    assert ">extra_experiment</h2>" in html and 'src="extra_experiment/plot.png"' in html
    assert ">Appendix</h2>" in html and "<p>hello</p>" in html
    for name in ("summary.csv", "paper_comparison.csv", "table5_rigid_tendon.html"):
        assert (built / name).is_file()


def test_report_is_readable_by_others(built: Path) -> None:
    mode = stat.S_IMODE((built / "report.html").stat().st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask


def test_rebase_links() -> None:
    out = _rebase_links(
        '<img src="a.png"><a href="#top"></a><a href="http://x/y"></a><img src="data:,">'
        "<a href='/abs'></a>",
        "sub",
    )
    assert 'src="sub/a.png"' in out and 'href="#top"' in out and 'href="http://x/y"' in out
    assert 'src="data:,"' in out and "href='/abs'" in out


def test_summary_is_rewritten_byte_identically(built: Path) -> None:
    before = (built / "summary.csv").read_bytes()
    reports.build_report(built, rebuild_outputs=True)
    assert (built / "summary.csv").read_bytes() == before


def test_atomic_write_keeps_old_file_on_failure(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "x.txt"
    _io.atomic_write_text(target, "old")

    def boom(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(_io.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        _io.atomic_write_text(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]


def test_cli_report(built: Path) -> None:
    (built / "report.html").unlink()
    result = CliRunner().invoke(main, ["report", str(built)])
    assert result.exit_code == 0, result.output
    assert (built / "report.html").is_file() and "report.html" in result.output
    # the figures were redrawn from the bundled data, and the manifest says so
    manifest = json.loads((built / "manifest.json").read_text())
    assert manifest["reference_data"] == reference_data_record()
    assert manifest["reference_data"]["source"] == "bundled"
    assert "bundled" in (built / "report.html").read_text()


def test_cli_report_broken_reference_data_is_a_one_line_error(tmp_path: Path) -> None:
    study = make_study(tmp_path, with_fig3=False, with_waveforms=False)
    before = (study / "manifest.json").read_bytes()
    ref = tmp_path / "ref"
    shutil.copytree(bundled_root(), ref)
    bad = ref / "kirsch1994" / "fig_KirschBoskovRymer1994_Fig10.csv"
    bad.write_text("x,Curve1\n1,2\n3\n")
    result = CliRunner().invoke(main, ["report", str(study), "--reference-data", str(ref)])
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and f"{bad}:3: expected 2 fields (x,y), got 1" in errors[0]
    assert not (study / "report.html").exists()  # nothing was rebuilt
    assert (study / "manifest.json").read_bytes() == before
    missing = tmp_path / "missing"
    result = CliRunner().invoke(main, ["report", str(study), "--reference-data", str(missing)])
    assert result.exit_code == 2 and f"{missing}: reference-data folder not found" in result.output


def test_cli_report_on_non_study_dir(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["report", str(tmp_path)])
    assert result.exit_code != 0
    assert "no trials.csv" in result.output


def test_build_report_bad_manifest(tmp_path: Path) -> None:
    study = make_study(tmp_path, with_fig3=False)
    (study / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="manifest.json"):
        reports.build_report(study)


def test_render_only_links_existing_outputs(tmp_path: Path) -> None:
    study = make_study(tmp_path, with_fig3=False, with_waveforms=False)
    path = reports.build_report(study, rebuild_outputs=False)
    html = path.read_text()
    # nothing written yet, so no file is linked (in-page links only)
    assert [u for u in LINK.findall(html) if not u.startswith("#")] == []
    assert "Table 4 (elastic tendon)" in html and not (study / "summary.csv").exists()


def test_cli_report_keeps_the_reference_data_the_study_recorded(tmp_path: Path) -> None:
    """`vexatlab report DIR` without --reference-data redraws from the folder the study (or an
    earlier report) recorded, not silently from the bundled data."""
    study = make_study(tmp_path, with_fig3=False, with_waveforms=False)
    ref = tmp_path / "ref"
    shutil.copytree(bundled_root(), ref)
    r = CliRunner().invoke(main, ["report", str(study), "--reference-data", str(ref)])
    assert r.exit_code == 0, r.output
    first = json.loads((study / "manifest.json").read_text())["reference_data"]
    assert first["source"] == "directory" and Path(first["path"]) == ref
    r = CliRunner().invoke(main, ["report", str(study)])
    assert r.exit_code == 0, r.output
    assert json.loads((study / "manifest.json").read_text())["reference_data"] == first
    shutil.rmtree(ref)
    r = CliRunner().invoke(main, ["report", str(study)])
    assert r.exit_code == 2 and str(ref) in r.output
