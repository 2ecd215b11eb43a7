"""Everything the paper reports, into one folder with one report (``vexatlab paper``).

Millard, Franklin & Herzog (eLife 2023): the Kirsch et al. (1994) study (Tables 4/5, Figs 5-8,
16) in the folder itself, and beside it, as sections of the same ``report.html``: Herzog &
Leonard 2002 (Figs 9, 17, 18), Leonard et al. 2010 (Fig. 10), force-length and force-velocity
(Figs 11, 12) and the App. B fitting chain. Each part keeps its own resumable cache, so an
interrupted run resumes where it stopped; ``paper.json`` records what ran and how long each
part took.
"""

from __future__ import annotations

import datetime as _dt
import html
import importlib
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from vexatlab._io import atomic_write_text, json_text, output_lock
from vexatlab.provenance import versions

#: The parts in the order they run; the sub-folder of each (the study is the folder itself).
PARTS: dict[str, str] = {
    "herzog-leonard-2002": "herzog-leonard-2002",
    "leonard-2010": "leonard-2010",
    "force-length": "force-length",
    "force-velocity": "force-velocity",
    "fit": "fit",
    "kirsch1994": ".",
}
EXPERIMENT_MODULES: dict[str, str] = {
    "herzog-leonard-2002": "vexatlab.experiments.herzog_leonard_2002",
    "leonard-2010": "vexatlab.experiments.leonard_2010",
    "force-length": "vexatlab.experiments.force_length",
    "force-velocity": "vexatlab.experiments.force_velocity",
}
PAPER_FILE = "paper.json"


def check_parts(only: Sequence[str] | None) -> list[str]:
    """The parts to run, in :data:`PARTS` order; ``ValueError`` naming an unknown one."""
    if only is None:
        return list(PARTS)
    bad = [p for p in only if p not in PARTS]
    if bad or not only:
        raise ValueError(f"parts {bad or list(only)!r}; allowed a non-empty subset of "
                         f"{', '.join(PARTS)}")  # fmt: skip
    return [p for p in PARTS if p in only]


def fit_section(summary: dict[str, Any], out_dir: Path) -> str:
    """The App. B fitting chain as a report fragment: every fitted value beside the preset's."""
    from vexatlab.experiments.common import section_html

    rows = []
    for tendon, rec in summary["models"].items():
        for r in rec["comparison"].values():
            rows.append({
                "tendon": tendon, "field": r["field"], "fitted": r["fitted"],
                "preset": r["preset"], "relative_error": r.get("relative_error"),
                "tolerance": r.get("tolerance"),
                "within_tolerance": r.get("within_tolerance"),
            })  # fmt: skip
    figures = [(p, p.stem.replace("_", " ")) for p in sorted(out_dir.glob("*.png"))]
    return section_html(
        "Appendix B: fitting the cat soleus parameters",
        html.escape(
            "The reference's fitting chain on the digitised data: maximum isometric force and "
            "passive force-length (Herzog & Leonard 2002), tendon damping (Netti et al.), titin "
            "geometry (Trombitás et al. 1998), titin-actin damping, crossbridge stiffness and "
            "damping (Kirsch et al. Fig. 12); each fitted value beside the preset's."
        ),
        pd.DataFrame(rows),
        figures,
        [],
        out_dir,
    )


def run_paper(
    out_dir: str | Path,
    *,
    only: Sequence[str] | None = None,
    quick: bool = False,
    jobs: int = 1,
    reference_data: str | Path | None = None,
    progress: bool = True,
    command: str = "",
    echo: Callable[[str], None] = print,
    simulation_tables: bool = False,
) -> dict[str, Any]:
    """Run the chosen parts into ``out_dir`` and build its one ``report.html``.

    Parameters
    ----------
    out_dir : path-like
        The paper folder: the Kirsch study in it, each other part in a sub-folder.
    only : sequence of str, optional
        Parts to run (:data:`PARTS`; default all).
    quick : bool, default False
        The reduced variant of every part (smoke test): the same sets as ``vexatlab study
        kirsch1994 --quick`` and ``vexatlab experiment NAME --quick`` (:func:`part_options`);
        the fitting chain has no reduced variant and runs in full.
    jobs : int, default 1
        Worker processes of each part; more than 1 also runs :data:`PARTS_AT_ONCE` parts at
        the same time (1: one part after another, in this process).
    reference_data : path-like, optional
        Folder laid out like the bundled reference data (default: the bundled data).
    progress : bool, default True
        Progress bars on stderr.
    command : str
        The command line, for the manifests.
    echo : callable
        Where the one-line progress of the parts goes.
    simulation_tables : bool, default False
        Also write every experiment's ``simulations/<name>.csv`` (the simulator's table of
        each trial, as ``vexatlab experiment`` does): ~190 MB of CSV whose formatting was a
        sixth of the paper's CPU time. The paper's figures and metrics do not need them, and
        the traces stay in each part's cache.

    Returns
    -------
    dict
        ``paper.json``'s content: per part its folder, wall time [s] and trial counts.
    """
    parts = check_parts(only)
    out = Path(out_dir)
    started = time.perf_counter()
    at_once = min(len(parts), PARTS_AT_ONCE if int(jobs) > 1 else 1)
    record: dict[str, Any] = {
        "command": command,
        "parts": {},
        "started_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "options": {"only": parts, "quick": quick, "jobs": jobs, "parts_at_once": at_once,
                    "simulation_tables": simulation_tables,
                    "reference_data": str(reference_data) if reference_data else "bundled"},
    }  # fmt: skip
    errors: list[BaseException] = []
    with output_lock(out, name=".vexatlab-paper.lock"):
        args = (out, quick, jobs, reference_data, command, simulation_tables)
        if at_once == 1:
            for i, part in enumerate(parts, start=1):
                echo(f"paper: [{i}/{len(parts)}] {part}")
                record["parts"][part] = run_part(part, *args, progress=progress)
        else:
            record["parts"] = _run_parts_at_once(parts, args, at_once, progress, echo, errors)
        if errors:
            # a failed part leaves its folder (and maybe the study's trials.csv) from an earlier
            # run: a report built now would show those as this run's results
            record["report"] = None
            (out / "report.html").unlink(missing_ok=True)
            failed = ", ".join(p for p, r in record["parts"].items() if r.get("error"))
            echo(f"paper: no report.html, since {failed} failed (rerun to resume)")
        elif (out / "trials.csv").is_file():
            import reports

            # every part's section.html, whichever ran last
            reports.build_report(out, rebuild_outputs=False)
            record["report"] = "report.html"
        else:
            record["report"] = None
            echo(f"paper: no Kirsch study in {out} (run the kirsch1994 part): no report.html")
        record["wall_s"] = time.perf_counter() - started
        record["finished_utc"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        record["versions"] = versions()
        atomic_write_text(out / PAPER_FILE, json_text(record))
    if errors:
        raise errors[0]
    return record


#: Parts run at the same time when ``jobs`` > 1: two keep two cores busy through the parts'
#: single-threaded outputs; more would multiply the processes (each part has its own pool of
#: ``jobs`` workers) for no gain on the CPU time, which is the floor.
PARTS_AT_ONCE = 2

#: The parts' relative cost (each part's wall time [s] in a warm two-at-a-time run on 2 cores,
#: benchmarks/bench_commands.py): the costliest start first, so that the two processes finish
#: close together.
PART_COST: dict[str, float] = {
    "kirsch1994": 32.9,
    "herzog-leonard-2002": 14.5,
    "fit": 9.1,
    "force-length": 9.1,
    "force-velocity": 6.1,
    "leonard-2010": 2.3,
}


def part_options(part: str, quick: bool) -> dict[str, Any]:
    """The options of an experiment part of the paper (and of ``compare --protocol all``):
    its ``quick`` set with ``quick`` (as ``vexatlab experiment NAME --quick``), else the
    whole of it (Herzog & Leonard: every speed and trial, the reference's rigid-tendon
    prestretch)."""
    options: dict[str, Any] = {"quick": quick}
    if part == "herzog-leonard-2002":
        options |= {"rt_prestretch": "reference", "speeds": None if quick else [3, 9, 27],
                    "trials": None if quick else [1, 2, 3]}  # fmt: skip
    return options


def run_part(
    part: str,
    out: Path,
    quick: bool,
    jobs: int,
    reference_data: str | Path | None,
    command: str,
    simulation_tables: bool = False,
    progress: bool = False,
) -> dict[str, Any]:
    """Run one part of the paper into its folder of ``out``; its record for ``paper.json``
    (folder, wall time [s], trial counts)."""
    from vexatlab.experiments import common
    from vexatlab.experiments.kirsch1994_study import run_study
    from vexatlab.fitting.chain import fit_all

    t0 = time.perf_counter()
    folder = out / PARTS[part]
    counts: dict[str, int] = {}
    if part in EXPERIMENT_MODULES:
        options = part_options(part, quick)
        tendons = ["rigid"] if part == "leonard-2010" else list(common.TENDONS)
        manifest = common.run_experiment(
            importlib.import_module(EXPERIMENT_MODULES[part]), folder,
            models=list(common.MODELS), tendons=tendons, reference_data=reference_data,
            jobs=jobs, progress=progress, options=options, command=command,
            simulation_tables=simulation_tables,
        )  # fmt: skip
        counts = manifest["counts"]
    elif part == "fit":
        summary = fit_all(reference_data, folder, echo=lambda _msg: None)
        atomic_write_text(folder / "section.html", fit_section(summary, folder))
    else:
        # run_paper builds the one report.html (every part's section) at the end
        manifest = run_study(out, quick=quick, jobs=jobs, reference_data=reference_data,
                             progress=progress, command=command, build_report=False)  # fmt: skip
        counts = manifest["counts"]
    return {"folder": PARTS[part], "wall_s": time.perf_counter() - t0, "counts": counts}


def _run_parts_at_once(
    parts: Sequence[str],
    args: tuple,
    at_once: int,
    progress: bool,
    echo: Callable[[str], None],
    errors: list[BaseException],
) -> dict[str, Any]:
    """Run ``parts`` in ``at_once`` forked processes, the costliest first.

    Much of a part's time outside its trials is single-threaded Python (its tables, figures
    and report section), so running two parts at once keeps both cores busy where running
    them one after another left one idle. Each part still runs its trials on its own pool of
    ``jobs`` workers. The kernels are compiled (or loaded) here first, so the parts fork with
    them instead of compiling at the same time. A part that fails is recorded with its error
    and the others complete; :func:`run_paper` raises the first error afterwards. The parts
    (and their workers) end with this process, however it ends: killed, they would hold the
    folder's locks and refuse the rerun.
    """
    import multiprocessing
    from concurrent.futures import as_completed

    from vexatlab.progress import Progress, log
    from vexatlab.simulate import warm_up
    from vexatlab.study import process_pool, task_result

    warm_up()
    # what every part imports, imported once here: the forked parts share it instead of each
    # importing it again
    for name in ("matplotlib.pyplot", "scipy.optimize", "scipy.signal", "reports", "sysid",
                 "perturbations",
                 "vexatlab.fitting.chain", "vexatlab.experiments.kirsch1994_study",
                 *EXPERIMENT_MODULES.values()):  # fmt: skip
        importlib.import_module(name)
    order = sorted(parts, key=lambda p: -PART_COST.get(p, 0.0))
    records: dict[str, Any] = {}
    context = multiprocessing.get_context("fork")
    bar = Progress(len(parts), f"paper ({at_once} parts at a time)", unit="parts",
                   show=progress)  # fmt: skip
    # the parts end with this process, however it ends (they hold the folder locks)
    with bar, process_pool(at_once, mp_context=context) as pool:
        futures = {pool.submit(run_part, p, *args): p for p in order}
        for fut in as_completed(futures):
            part = futures[fut]
            try:
                records[part] = task_result(fut, f"the part {part}")
            except Exception as exc:  # noqa: BLE001 - one failing part must not stop the others
                failed = 1
                errors.append(exc)
                records[part] = {"folder": PARTS[part], "wall_s": None, "counts": {},
                                 "error": f"{type(exc).__name__}: {exc}"}  # fmt: skip
                echo(f"paper: {part} failed: {type(exc).__name__}: {exc}")
            else:
                failed = 0
                if not progress:
                    echo(f"paper: {part} done ({records[part]['wall_s']:.1f} s)")
            log("part", f"paper\t{part}\t{'failed' if failed else 'ok'}\t"
                        f"{records[part]['wall_s'] or 0:.2f} s")  # fmt: skip
            bar.update(1, failed=failed)
    return {p: records[p] for p in parts}
