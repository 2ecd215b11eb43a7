"""Peak memory and wall time of reading one muscle from a large ``.osim`` file (issue 24).

Builds a file of ``--size-mb`` MB from ``tests/fixtures/opensim/two_muscle_model.osim``: the
model's ``cat_soleus`` muscle copied under new names until the file has the size (the shape of a
big model: many muscles), or, with ``--shape path``, one muscle whose path has that many path
points. Then, in a fresh interpreter each, ``read_osim_muscle(file, "cat_soleus")`` and
``list_muscles(file)``: the peak resident memory (``ru_maxrss`` of the child) and the wall time.

    python benchmarks/osim_memory.py --size-mb 250
    python benchmarks/osim_memory.py --size-mb 250 --code /work/main   # another checkout

Measured (2 shared cores under load, 2026-12-24), peak RSS with the imports (131 MB) included,
before (whole tree kept, 748e80f) -> after (streamed):

* 250 MB of muscles: read_osim_muscle 1028 MB -> 140 MB (wall 50 s -> 26 s), list_muscles
  914 MB -> 27 MB;
* 250 MB in one muscle's path points: read_osim_muscle 1575 MB -> 131 MB (wall 72 s -> 97 s),
  list_muscles 1457 MB -> 14 MB (the issue's 2.15 GB was another file of the same size).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIXTURE = ROOT / "tests" / "fixtures" / "opensim" / "two_muscle_model.osim"

CHILD = """
import resource, sys, time
sys.path.insert(0, {code!r})
from vexatlab.muscle_io import list_muscles, read_osim_muscle
t0 = time.perf_counter()
{call}
wall = time.perf_counter() - t0
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, wall)
"""


def build(path: Path, size_mb: float, shape: str) -> None:
    """Write the large file: copies of the muscle, or one muscle with a long path."""
    text = FIXTURE.read_text()
    muscle = re.search(
        r"<Millard2012EquilibriumMuscle name=\"cat_soleus\">.*?</Millard2012EquilibriumMuscle>",
        text,
        re.S,
    ).group(0)
    head, tail = text.split(muscle)
    target = int(size_mb * 1e6)
    with path.open("w") as f:
        if shape == "muscles":
            f.write(head + muscle)
            n = 0
            while f.tell() < target:
                n += 1
                f.write(muscle.replace('name="cat_soleus"', f'name="copy_{n}"', 1))
            f.write(tail)
            return
        before, after = muscle.split("</objects>", 1)
        f.write(head + before)
        point = (
            '<PathPoint name="p{}"><socket_parent_frame>/ground</socket_parent_frame>'
            "<location>0 0 0</location></PathPoint>\n"
        )
        n = 0
        while f.tell() < target:
            n += 1
            f.write(point.format(n))
        f.write("</objects>" + after + tail)


def measure(code: str, call: str) -> tuple[float, float]:
    """(peak RSS [MB], wall time [s]) of ``call`` in a fresh interpreter."""
    src = CHILD.format(code=code, call=call)
    out = subprocess.run([sys.executable, "-c", src], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(out.stderr.strip().splitlines()[-1])
    rss_kb, wall = out.stdout.split()
    return int(rss_kb) / 1024.0, float(wall)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size-mb", type=float, default=250.0)
    ap.add_argument("--shape", choices=("muscles", "path"), default="muscles")
    ap.add_argument("--code", default=str(ROOT), help="checkout whose vexatlab is measured")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.osim"
        t0 = time.perf_counter()
        build(path, args.size_mb, args.shape)
        size = os.path.getsize(path) / 1e6
        print(
            f"{path.name}: {size:.1f} MB ({args.shape}), built in {time.perf_counter() - t0:.1f} s"
        )
        baseline, _ = measure(args.code, "import vexatlab.params.opensim")
        for call in (
            f"read_osim_muscle({str(path)!r}, 'cat_soleus')",
            f"list_muscles({str(path)!r})",
        ):
            rss, wall = measure(args.code, call)
            print(
                f"{call.split('(')[0]}: peak RSS {rss:.0f} MB (interpreter + imports alone "
                f"{baseline:.0f} MB), wall {wall:.2f} s"
            )


if __name__ == "__main__":
    main()
