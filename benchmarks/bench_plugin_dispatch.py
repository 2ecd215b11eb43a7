"""What a model from outside the package costs, by mechanism (docs/adding-a-model.md).

Three measurements, each in a fresh interpreter:

* ``plugin``: the example plugin (``examples/plugins``, a standard linear solid with one
  state) through vexatlab's mechanism: its kernels compiled as C callbacks in a generated,
  cached module and called through their addresses from the one compiled dispatch. Reports
  the callbacks' compile time (fresh kernel cache; the integrator already cached) and the
  median wall time of a Kirsch trial (1.6 mm, 90 Hz, reference waveform).
* ``static``: the same model compiled *into* the integer dispatch, as a generated dispatch
  module would do (the alternative mechanism): numba's cache in an empty folder, so the whole
  integrator is compiled for this model set; reports that compile time and the same trial's
  median wall time.
* ``builtin``: the median wall time of built-in trials (VEXAT elastic, Hill rigid, EHTM) of the
  same protocol, for the before/after comparison: run it with ``--code DIR`` pointing at
  another checkout (``git archive main | tar -x -C DIR``) to time the code before the change.

Usage::

    python benchmarks/bench_plugin_dispatch.py [--repeats 7] [--code DIR]

Prints one JSON object per measurement. Never asserted in tests.

Measured 2026-12-24 on the shared 2-core machine (three runs; the load changed between them),
wall time per trial, median (min) [ms]:

=====================  ==========================  ==========================
run                    plugin, C callbacks         same model compiled in
=====================  ==========================  ==========================
1 (``--repeats 7``)    26.5 (25.1), compile 2.0 s  23.8 (19.6), compile 118 s
2 (``--repeats 9``)    7.9 (7.8), compile 0.46 s   16.4 (11.8), compile 46 s
3 (``--repeats 9``)    15.6 (7.5), compile 0.72 s  21.2 (16.5), compile 74 s
=====================  ==========================  ==========================

Built-ins, before (``--code`` = a ``git archive`` of commit 748e80f) / after, two alternating
runs, median (min) [ms]: VEXAT elastic 102 (98), 218 (124) / 148 (97), 193 (179); EHTM
elastic 25.9 (24.3), 37.1 (36.8) / 24.0 (23.5), 47.1 (44.9). (Hill rigid integrates nothing
at rest, its 1.3-1.6 ms are the output evaluation.) docs/adding-a-model.md discusses them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "examples" / "plugins" / "vexatlab_sls" / "model.py"

_TRIAL = """
import time, json, statistics
import numpy as np
import perturbations
from vexatlab.models import registry
from vexatlab.simulate import simulate

waves = perturbations.reference_waveforms()
w = waves.get(1.6, 90)

def trial(name, tendon, fit_damping=None):
    m = registry.get(name)
    p = (m.default_parameters(tendon) if name not in ("vexat", "hill") else
         __import__("vexatlab.presets", fromlist=["x"]).cat_soleus(tendon=tendon, model=name))
    op = m.operating_point(p, tendon, 5.0)
    start = time.perf_counter()
    r = simulate(name, p, waves.time_s, op.path_length_m + w.length_m, w.velocity_m_per_s,
                 op.excitation, tendon=tendon)
    return time.perf_counter() - start, r

def median_of(name, tendon, repeats):
    first, r = trial(name, tendon)
    times = [trial(name, tendon)[0] for _ in range(repeats)]
    return {"model": name, "tendon": tendon, "first_s": first,
            "median_s": statistics.median(times), "min_s": min(times),
            "n_steps": r.solver.get("n_steps"), "n_samples": int(waves.time_s.size)}
"""

_STATIC_DISPATCH = """
from numba import njit
from vexatlab.models import registry as _r
from vexatlab.models import degroote2016 as _degroote2016, ehtm as _ehtm, hill as _hill
from vexatlab.models import spring_damper as _spring_damper, vexat as _vexat
from vexatlab.models.jacobians import hill_jacobian_cached, vexat_jacobian_cached
import sys
_sls = sys.modules[{module!r}]


@njit(cache=True, _nrt=False)
def model_evaluate(kind, address, y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    if kind == 0:
        _vexat.vexat_evaluate_cached(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 1:
        _hill.hill_evaluate_cached(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 2:
        _spring_damper.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 3:
        _ehtm.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 4:
        _degroote2016.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 5:
        _sls.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    else:
        return False
    return True


@njit(cache=True, _nrt=False)
def model_jacobian(kind, address, y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    if kind == 0:
        return vexat_jacobian_cached(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 1:
        return hill_jacobian_cached(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 2:
        return _spring_damper.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 3:
        return _ehtm.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 4:
        return _degroote2016.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 5:
        return _sls.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    return False
"""


def _run(code: str, env: dict[str, str] | None = None, pythonpath: str | None = None) -> dict:
    full_env = dict(os.environ, **(env or {}))
    if pythonpath:
        full_env["PYTHONPATH"] = pythonpath + os.pathsep + full_env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=full_env, check=False)  # fmt: skip
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def plugin(repeats: int) -> dict:
    """The plugin through the C-callback mechanism (fresh kernel cache)."""
    with tempfile.TemporaryDirectory() as kc:
        code = _TRIAL + textwrap.dedent(f"""
            m = registry.load_model_file({str(PLUGIN)!r})
            t0 = time.perf_counter()
            registry.dispatch("sls")
            compile_s = time.perf_counter() - t0
            res = median_of("sls", "rigid", {repeats})
            res.update(mechanism="C callbacks by address (vexatlab)", callback_compile_s=compile_s)
            print(json.dumps(res))
        """)
        return _run(code, {"VEXATLAB_KERNEL_CACHE": kc})


def static(repeats: int) -> dict:
    """The plugin compiled into the integer dispatch (a generated dispatch module)."""
    with tempfile.TemporaryDirectory() as tmp:
        code = _TRIAL.replace("from vexatlab.simulate import simulate\n", "") + textwrap.dedent(f"""
            import importlib.util, sys
            m = registry.load_model_file({str(PLUGIN)!r})
            module = m.__class__.__module__
            src = {_STATIC_DISPATCH!r}.format(module=module)
            path = {tmp!r} + "/generated_dispatch.py"
            open(path, "w").write(src)
            spec = importlib.util.spec_from_file_location("generated_dispatch", path)
            gen = importlib.util.module_from_spec(spec); spec.loader.exec_module(gen)
            registry.model_evaluate = gen.model_evaluate
            registry.model_jacobian = gen.model_jacobian
            registry._COMPILED_KINDS["sls"] = 5
            from vexatlab.simulate import simulate
            from vexatlab.simulation import system
            assert system.model_evaluate is gen.model_evaluate
            t0 = time.perf_counter()
            first, _ = trial("sls", "rigid")
            compile_s = time.perf_counter() - t0
            res = median_of("sls", "rigid", {repeats})
            res.update(mechanism="compiled into the integer dispatch (generated module)",
                       integrator_compile_s=compile_s)
            print(json.dumps(res))
        """)
        return _run(code, {"NUMBA_CACHE_DIR": str(Path(tmp) / "numba")})


def builtin(repeats: int, code_dir: str | None) -> list[dict]:
    """Built-in trials (run from ``code_dir`` instead of this checkout, when given)."""
    rows = []
    for name, tendon in (("vexat", "elastic"), ("hill", "rigid"), ("ehtm", "elastic")):
        code = _TRIAL + f"res = median_of({name!r}, {tendon!r}, {repeats})\n"
        if code_dir:
            # the editable install's finder comes before sys.path: drop it, put code_dir first
            code = (
                "import sys\n"
                f"sys.path.insert(0, {code_dir!r})\n"
                "sys.meta_path[:] = [f for f in sys.meta_path if not "
                "getattr(f, '__module__', '').startswith('__editable__')]\n"
            ) + code
            code += f"import vexatlab\nassert vexatlab.__file__.startswith({code_dir!r})\n"
        code += f"res['code'] = {code_dir or 'this checkout'!r}\nprint(json.dumps(res))\n"
        rows.append(_run(code))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--code", default=None, help="another checkout to time built-ins from")
    ap.add_argument("--parts", default="plugin,static,builtin")
    args = ap.parse_args()
    parts = args.parts.split(",")
    if "plugin" in parts:
        print(json.dumps(plugin(args.repeats)), flush=True)
    if "static" in parts:
        print(json.dumps(static(args.repeats)), flush=True)
    if "builtin" in parts:
        for row in builtin(args.repeats, args.code):
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(json.dumps({"bench_wall_s": time.perf_counter() - t0}))
