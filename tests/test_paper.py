"""`vexatlab paper` (issue 16): the parts into one folder, their sections in one report."""

from __future__ import annotations

import json
import shutil

from click.testing import CliRunner

from vexatlab.cli import main


def test_paper_parts_share_one_report(tmp_path, kirsch_quick_dir):
    out = tmp_path / "paper"
    shutil.copytree(kirsch_quick_dir, out)  # the quick study, cached: the part resumes
    res = CliRunner().invoke(main, ["paper", "--only", "leonard-2010,kirsch1994,fit", "--quick",
                                    "--jobs", "1", "--no-progress", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    record = json.loads((out / "paper.json").read_text())
    # the parts run in the paper's order, whatever the order of --only
    assert list(record["parts"]) == ["leonard-2010", "fit", "kirsch1994"]
    assert record["parts"]["kirsch1994"]["counts"]["computed"] == 0  # resumed from the cache
    assert record["parts"]["leonard-2010"]["counts"]["ok"] > 0
    for rel in ("leonard-2010/section.html", "fit/section.html", "fit/cat_soleus_ET.toml",
                "report.html"):
        assert (out / rel).is_file(), rel  # fmt: skip
    html = (out / "report.html").read_text()
    # the answer first, then the study, then the parts' sections (sorted by folder name)
    assert html.index('id="answer"') < html.index("Appendix B") < html.index("Leonard, Joumaa")
    assert 'src="fit/' in html and 'src="leonard-2010/' in html  # links rebased into the parts
    assert "paper: 3 parts" in res.output


def test_paper_unknown_part_is_an_error_before_any_work(tmp_path):
    out = tmp_path / "paper"
    res = CliRunner().invoke(main, ["paper", "--only", "kirsch1994,table9", "--out", str(out)])
    assert res.exit_code == 2 and "table9" in res.output and "allowed" in res.output
    assert not out.exists()
