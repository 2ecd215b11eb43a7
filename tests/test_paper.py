"""`vexatlab paper` (issue 16): the parts into one folder, their sections in one report."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.experiments import paper as paper_module


def test_paper_parts_share_one_report(tmp_path, kirsch_quick_dir, monkeypatch):
    import reports

    out = tmp_path / "paper"
    shutil.copytree(kirsch_quick_dir, out)  # the quick study, cached: the part resumes
    # without its report the study's outputs are rewritten, not reused; the paper, not the
    # study part, builds the one report.html
    (out / "report.html").unlink()
    builds = []
    build_report = reports.build_report
    monkeypatch.setattr(reports, "build_report",
                        lambda *a, **k: builds.append(a) or build_report(*a, **k))  # fmt: skip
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
    assert len(builds) == 1
    assert json.loads((out / "manifest.json").read_text())["outputs_reused"] is False


def test_paper_unknown_part_is_an_error_before_any_work(tmp_path):
    out = tmp_path / "paper"
    res = CliRunner().invoke(main, ["paper", "--only", "kirsch1994,table9", "--out", str(out)])
    assert res.exit_code == 2 and "table9" in res.output and "allowed" in res.output
    assert not out.exists()


def test_paper_parts_at_once_equal_one_after_another(tmp_path):
    """--jobs 2 runs two parts at the same time (forked): the same numbers as one by one, no
    simulation tables unless asked for, and the choice in paper.json."""
    args = ["paper", "--only", "leonard-2010,force-velocity", "--quick", "--no-progress"]
    one, two = tmp_path / "one", tmp_path / "two"
    res1 = CliRunner().invoke(main, [*args, "--jobs", "1", "--out", str(one)])
    res2 = CliRunner().invoke(main, [*args, "--jobs", "2", "--out", str(two),
                                     "--simulation-tables"])  # fmt: skip
    assert res1.exit_code == 0, res1.output
    assert res2.exit_code == 0, res2.output
    for part in ("leonard-2010", "force-velocity"):
        # every column but the trials' wall times, exactly
        first, second = (pd.read_csv(d / part / "metrics.csv").drop(columns="wall_s")
                         for d in (one, two))  # fmt: skip
        pd.testing.assert_frame_equal(first, second, check_exact=True)
        assert not (one / part / "simulations").exists()
        assert any((two / part / "simulations").glob("*.csv"))
        manifest = json.loads((one / part / "manifest.json").read_text())
        assert manifest["options"]["simulation_tables"] is False
    rec1 = json.loads((one / "paper.json").read_text())
    rec2 = json.loads((two / "paper.json").read_text())
    assert rec1["options"]["parts_at_once"] == 1 and rec2["options"]["parts_at_once"] == 2
    assert rec2["options"]["simulation_tables"] is True
    assert list(rec2["parts"]) == ["leonard-2010", "force-velocity"]
    # a rerun without tables removes the tables of the earlier run (nothing older than the
    # manifest stays behind)
    res3 = CliRunner().invoke(main, [*args, "--jobs", "1", "--out", str(two)])
    assert res3.exit_code == 0, res3.output
    assert not (two / "force-velocity" / "simulations").exists()


_run_part = paper_module.run_part


def _failing_run_part(part, *args, **kwargs):
    if part == "leonard-2010":
        raise RuntimeError("a part that fails")
    return _run_part(part, *args, **kwargs)


def test_a_failing_part_is_recorded_and_the_others_complete(tmp_path, monkeypatch):
    monkeypatch.setattr(paper_module, "run_part", _failing_run_part)  # inherited by the fork
    out = tmp_path / "paper"
    res = CliRunner().invoke(main, ["paper", "--only", "leonard-2010,force-velocity", "--quick",
                                    "--jobs", "2", "--no-progress", "--out", str(out)])  # fmt: skip
    assert res.exit_code != 0
    assert "a part that fails" in res.output
    assert "leonard-2010 done" not in res.output and "force-velocity done" in res.output
    record = json.loads((out / "paper.json").read_text())
    assert "a part that fails" in record["parts"]["leonard-2010"]["error"]
    assert record["parts"]["force-velocity"]["counts"]["ok"] > 0
    assert (out / "force-velocity" / "metrics.csv").is_file()
    # no report from a run with a failed part (it could show an earlier run's results)
    assert record["report"] is None and not (out / "report.html").exists()
    assert "no report.html" in res.output


# ---- a killed paper leaves no process behind (issue 24) --------------------------------------

#: Runs ``vexatlab paper`` with every part replaced by tests._toy_trials.sleepy_part (two parts
#: at once, each with two trial workers) and the kernels' warm-up skipped: the paper's process
#: tree in a few seconds, without its CPU time.
_SLEEPY_PAPER = """
import sys
sys.path.insert(0, {root!r})
import vexatlab.simulate
from vexatlab.experiments import paper
from tests._toy_trials import sleepy_part
paper.run_part = sleepy_part
vexatlab.simulate.warm_up = lambda: None
from vexatlab.cli import main
main(sys.argv[1:], prog_name="vexatlab")
"""


def _descendants(pid: int) -> list[int]:
    """Every live descendant of ``pid`` (Linux /proc)."""
    from pathlib import Path

    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = []
        for task in Path(f"/proc/{p}/task").glob("*"):  # children of every thread
            try:
                kids += [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                continue
        out += kids
        todo += kids
    return out


def _alive(pids):
    from pathlib import Path

    alive = []
    for p in pids:
        try:
            status = Path(f"/proc/{p}/status").read_text()
        except OSError:
            continue
        if "zombie" not in status.lower():
            alive.append(p)
    return alive


@pytest.mark.parametrize("sig", ["SIGKILL", "SIGTERM"])
def test_a_killed_paper_leaves_no_part_running_and_the_rerun_runs(tmp_path, sig):
    """The reported defect: after kill -9 (or kill) of `vexatlab paper`, its part processes
    ran on (alive 98 s later) holding the folder lock, and the rerun was refused."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from vexatlab.commands._runs import available_cores

    if not Path("/proc/self/task").is_dir():
        pytest.skip("needs Linux /proc to see the process tree")
    if available_cores() < 2:
        pytest.skip("parts run in their own processes only with --jobs >= 2")
    root = str(Path(__file__).resolve().parents[1])
    script = _SLEEPY_PAPER.format(root=root)
    out = tmp_path / "paper"
    args = [sys.executable, "-c", script, "paper", "--only", "leonard-2010,force-length",
            "--jobs", "2", "--no-progress", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(args, env=os.environ | {"VEXATLAB_TEST_SLEEP_S": "120"},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    tree: list[int] = []
    try:
        deadline = time.monotonic() + 120
        # two parts, each with two trial workers
        while time.monotonic() < deadline and len(tree) < 6:
            time.sleep(0.2)
            tree = _descendants(proc.pid)
        assert len(tree) >= 6, f"the paper started {len(tree)} processes, not 2 parts + 4"
        time.sleep(1.0)  # the workers are in their trials
        os.kill(proc.pid, getattr(signal, sig))
        proc.wait(timeout=30)
        t0 = time.monotonic()
        alive = _alive(tree)
        while alive and time.monotonic() - t0 < 10.0:
            time.sleep(0.1)
            alive = _alive(tree)
        assert not alive, f"{len(alive)} of {len(tree)} processes alive 10 s after {sig}"
        # the rerun is not refused by a lock: it runs (quickly, this time) and exits 0
        rerun = subprocess.run(args, env=os.environ | {"VEXATLAB_TEST_SLEEP_S": "0"},
                               capture_output=True, text=True, timeout=120)  # fmt: skip
        assert rerun.returncode == 0, rerun.stderr
        assert "another vexatlab run" not in rerun.stderr
    finally:
        proc.kill()
        for p in _alive(tree):
            os.kill(p, signal.SIGKILL)


def test_a_part_whose_process_dies_is_one_line_exit_2(tmp_path, monkeypatch):
    """A part's process killed (e.g. by the OS, out of memory): one line naming it, exit 2,
    not BrokenProcessPool's traceback and exit 1; paper.json records it."""
    import vexatlab.simulate
    from tests._toy_trials import dying_part
    from vexatlab.commands._runs import available_cores

    if available_cores() < 2:
        pytest.skip("parts run in their own processes only with --jobs >= 2")
    monkeypatch.setattr(paper_module, "run_part", dying_part)  # inherited by the fork
    monkeypatch.setattr(vexatlab.simulate, "warm_up", lambda: None)
    out = tmp_path / "paper"
    res = CliRunner().invoke(main, ["paper", "--only", "leonard-2010,force-velocity",
                                    "--jobs", "2", "--no-progress", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    errors = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "ended abruptly while running the part" in errors[0]
    record = json.loads((out / "paper.json").read_text())
    assert all("ExecutorError" in r["error"] for r in record["parts"].values())
