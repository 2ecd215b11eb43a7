"""Progress a person can read anywhere (issue 27, item 4): lines without a terminal, the
compile notice before the compile, ``--quiet``, ``--log``."""

import io
import re
import sys

import pytest
from click.testing import CliRunner

from tests._toy_trials import sleepy_trial, toy_trial
from vexatlab import progress, simulate
from vexatlab.cli import main
from vexatlab.study import run_trials

#: A periodic line: done/total, failures, elapsed, ETA.
LINE = re.compile(r"(\S+): (\d+)/(\d+) trials done, (\d+) failed, \d+:\d\d:\d\d elapsed, "
                  r"ETA (\d+:\d\d:\d\d|unknown)")  # fmt: skip


def _trial_lines(log_text):
    return [line.split("\t") for line in log_text.splitlines() if line.split("\t")[1] == "trial"]


def _slow_or_failing(spec):
    """Sleeps, then fails for a negative x (module-level: picklable for workers)."""
    import time

    time.sleep(spec["sleep_s"])
    return toy_trial(spec)


def test_without_a_tty_the_runner_prints_periodic_lines_with_eta(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("VEXATLAB_PROGRESS_INTERVAL_S", "0.1")
    specs = [{"x": float(x), "sleep_s": 0.15} for x in (1, -1, 2, 3, 4, 5)]
    with progress.configure(log_path=tmp_path / "run.log", command="test"):
        _, counts = run_trials(specs, _slow_or_failing, tmp_path / "c", label="toy")
    err = capsys.readouterr().err
    assert counts["failed"] == 1
    assert "toy: 6 trials to run" in err.splitlines()[0]
    periodic = [m.groups() for m in map(LINE.match, err.splitlines()) if m]
    assert len(periodic) >= 4, err  # ~0.9 s of trials, a line every 0.1 s
    assert all(g[0] == "toy" and g[2] == "6" for g in periodic)
    assert any(g[4] != "unknown" for g in periodic), err  # an ETA once a trial is done
    assert any(g[3] == "1" for g in periodic)  # the failure is counted
    assert err.splitlines()[-1].startswith("toy: 6/6 trials done, 1 failed, ")
    # the log: one line per trial, its status and seconds
    trials = _trial_lines((tmp_path / "run.log").read_text())
    assert len(trials) == 6
    assert sorted(t[4] for t in trials) == ["failed", *["ok"] * 5]
    assert all(float(t[5].removesuffix(" s")) >= 0.15 for t in trials)
    assert "x = -1.0 is negative" in next(t for t in trials if t[4] == "failed")[-1]


def test_lines_keep_coming_while_one_trial_runs(tmp_path, capsys, monkeypatch):
    """Without a terminal the lines come from a timer: one long trial is no silence."""
    monkeypatch.setenv("VEXATLAB_PROGRESS_INTERVAL_S", "0.1")
    run_trials([{"x": 1.0, "sleep_s": 0.8}], sleepy_trial, tmp_path, label="long")
    err = capsys.readouterr().err
    assert len(re.findall(r"long: 0/1 trials done, 0 failed, .* ETA unknown", err)) >= 4, err


def test_quiet_and_no_progress_print_no_progress_lines(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("VEXATLAB_PROGRESS_INTERVAL_S", "0.05")
    specs = [{"x": float(i), "sleep_s": 0.1} for i in range(4)]
    with progress.configure(quiet=True, log_path=tmp_path / "q.log"):
        run_trials(specs, sleepy_trial, tmp_path / "q", label="toy")
        progress.note("compiling the numerical kernels: expected ~75 s")
    run_trials(specs, sleepy_trial, tmp_path / "n", label="toy", progress=False)
    assert capsys.readouterr().err == ""
    # the log holds every trial and the run's last line whatever is shown
    log_text = (tmp_path / "q.log").read_text()
    assert len(_trial_lines(log_text)) == 4 and "\ttoy: 4/4 trials done, 0 failed, " in log_text
    assert "\tnote\tcompiling the numerical kernels" in log_text


def test_with_a_tty_it_is_the_progress_bar(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    with progress.Progress(3, "bar", every_s=0.01) as bar:
        for _ in range(3):
            bar.update(1)
    assert "bar (0 cached)" in term.getvalue() and "3/3" in term.getvalue()
    assert not LINE.search(term.getvalue())


def test_the_compile_notice_comes_before_the_compile(monkeypatch, capsys):
    events = []
    monkeypatch.setattr(simulate, "kernels_cached", lambda: False)
    monkeypatch.setattr(simulate, "_warm_up", lambda: events.append("compile"))
    monkeypatch.setattr(progress, "note", lambda text: events.append(text))
    simulate.warm_up()
    assert len(events) == 3 and events[1] == "compile"
    assert events[0].startswith("compiling the numerical kernels: expected ~75 s")
    assert events[2].startswith("compiled the numerical kernels in ")
    # a warm cache: no notice
    events.clear()
    monkeypatch.setattr(simulate, "kernels_cached", lambda: True)
    simulate.warm_up()
    assert events == ["compile"]


def _noting_trial(spec):
    progress.note("TRIAL RUNS")
    return toy_trial(spec)


def test_one_worker_says_before_its_first_trial_that_it_compiles(tmp_path, monkeypatch, capsys):
    """Without a warm-up (one worker) the first trial compiles: the notice comes before it."""
    monkeypatch.setattr(simulate, "kernels_cached", lambda: False)
    run_trials([{"x": 1.0}, {"x": 2.0}], _noting_trial, tmp_path, jobs=1, warm_up=lambda: None,
               progress=False)  # fmt: skip
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("compiling the numerical kernels: expected ~")
    assert lines[1:] == ["TRIAL RUNS", "TRIAL RUNS"]
    # trials that do not simulate (no warm-up given) say nothing of kernels
    run_trials([{"x": 3.0}], _noting_trial, tmp_path, jobs=1, progress=False)
    assert capsys.readouterr().err.splitlines() == ["TRIAL RUNS"]


def test_the_interval_is_validated(monkeypatch):
    monkeypatch.setenv("VEXATLAB_PROGRESS_INTERVAL_S", "-3")
    with pytest.raises(ValueError, match="VEXATLAB_PROGRESS_INTERVAL_S = '-3'; allowed a pos"):
        progress.interval_s()
    monkeypatch.setenv("VEXATLAB_PROGRESS_INTERVAL_S", "")
    assert progress.interval_s() == progress.DEFAULT_INTERVAL_S == 10.0


def test_study_without_a_tty_quiet_and_log(tmp_path, monkeypatch):
    """The command end to end (CliRunner: stderr is not a terminal): lines with done/total
    and ETA, the log with one line per trial (status, seconds), and --quiet prints none."""
    monkeypatch.setenv("VEXATLAB_PROGRESS_INTERVAL_S", "0.2")
    out, log_file = tmp_path / "s", tmp_path / "logs" / "study.log"
    args = ["study", "kirsch1994", "--quick", "--models", "hill", "--jobs", "1", "--out",
            str(out), "--log", str(log_file)]  # fmt: skip
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    err = res.stderr.splitlines()
    assert err[0] == "kirsch1994: 20 trials to run"
    periodic = [m.groups() for m in map(LINE.match, err) if m]
    assert periodic and all(g[0] == "kirsch1994" and g[2] == "20" for g in periodic), err
    assert "kirsch1994: 20/20 trials done, 0 failed, " in res.stderr
    log_text = log_file.read_text()
    trials = _trial_lines(log_text)
    assert len(trials) == 20 and {t[4] for t in trials} == {"ok"}
    assert all(re.fullmatch(r"\d+\.\d\d s", t[5]) for t in trials)
    assert log_text.splitlines()[0].split("\t")[1] == "start"
    assert log_text.splitlines()[-1].endswith("\tend\texit status 0")
    # --quiet: no progress on stderr; the same log is appended to, not replaced
    res = CliRunner().invoke(main, [*args, "--quiet"])
    assert res.exit_code == 0, res.output
    assert "trials to run" not in res.stderr and not LINE.search(res.stderr)
    assert "kirsch1994: 20 trials (20 from cache" in res.stdout
    assert log_file.read_text().startswith(log_text)
    assert log_file.read_text().count("\tstart\t") == 2


def test_a_log_that_cannot_be_written_is_a_usage_error(tmp_path):
    res = CliRunner().invoke(main, ["study", "kirsch1994", "--quick", "--out",
                                    str(tmp_path / "s"), "--log", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 2 and "--log" in res.output
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("name", ["study", "compare", "paper", "experiment", "sweep"])
def test_every_long_command_has_the_progress_options(name):
    res = CliRunner().invoke(main, [name, "--help"])
    assert res.exit_code == 0
    for text in ("--quiet", "--log FILE", "VEXATLAB_PROGRESS_INTERVAL_S"):
        assert text in res.output, (name, text)
