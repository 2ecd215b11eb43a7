"""The cold-compile split of :func:`vexatlab.simulate.warm_up` (issue 16).

The helper process compiles the shared kernels by signature; if those signatures drifted from
the argument types the integrator really passes, the helper's work would be wasted (never
wrong: the caller compiles its own). These tests pin the signatures to the real types, and
check that warm_up gives the same simulation with and without the helper.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import typeof
from numba.core import types
from numba.core.typing.typeof import Purpose

from vexatlab.models import registry
from vexatlab.protocols import operating_point
from vexatlab.simulate import build_problem, simulate, warm_up
from vexatlab.simulation import rosenbrock as ros
from vexatlab.simulation import system


@pytest.mark.parametrize("model", registry.names())
def test_helper_signatures_use_the_real_problem_type(model):
    spec = registry.get(model)
    tendon = spec.tendons[0]
    params = spec.default_parameters(tendon)
    t = np.linspace(0.0, 0.01, 5)
    exc = np.float64(0.5)
    problem, _ = build_problem(model, params, t, np.full_like(t, 0.05), np.zeros_like(t),
                               float(exc), tendon=tendon)  # fmt: skip
    real = typeof(problem)
    for part, _kernel, sig in ros.shared_kernel_signatures():
        if part != "step-control":
            assert real in sig, sig
    # the tableau is a global of integrate: typed as a constant (read-only arrays)
    tab = ros.shared_kernel_signatures()[1][2][0]
    assert tab == typeof(ros.RODAS4, Purpose.constant)
    # want_outputs is a runtime boolean, not a Literal[bool] (one specialisation, not two)
    assert ros.shared_kernel_signatures()[0][2][-1] == types.boolean
    assert typeof(system.NO_OUTPUTS) == typeof(system.OUTPUTS) == types.boolean


def test_every_part_is_named_and_an_unknown_part_is_an_error():
    parts = {part for part, _, _ in ros.shared_kernel_signatures()}
    assert parts == set(ros.KERNEL_PARTS)
    with pytest.raises(
        ValueError, match="allowed: vector-field, steppers, outputs, jacobian, step-control"
    ):
        ros.compile_shared_kernels(("everything",))


_REAL_SIGNATURES = """
import numpy as np
from vexatlab.models import registry
from vexatlab.protocols import operating_point
from vexatlab.simulate import build_problem, simulate
from vexatlab.simulation import rosenbrock as ros, system

t = np.linspace(0.0, 0.019, 20)
p = registry.get("vexat").default_parameters("elastic")
op = operating_point("vexat", p, "elastic", 5.0)
lp = np.full_like(t, op.path_length_m)
# one Problem type serves every model (the registry dispatches inside the kernels)
simulate("vexat", p, t, lp, np.zeros_like(t), op.excitation, tendon="elastic")
problem, packed = build_problem("vexat", p, t, lp, np.zeros_like(t), 0.5, tendon="elastic")
system.system_rhs(problem, 0.0, np.zeros(packed.n_states + 1), np.empty(packed.n_states + 1),
                  np.empty(problem.n_outputs))
for part, kernel, sig in ros.shared_kernel_signatures():
    print(part, kernel.__name__, tuple(sig) in [tuple(s) for s in kernel.signatures])
"""


def test_every_pinned_signature_is_one_the_simulator_really_compiles(tmp_path):
    # a fresh interpreter with an empty numba cache that never calls compile_shared_kernels:
    # the kernels get the signatures simulate and integrate really pass, and each pinned one
    # must be among them. (With a warm cache the integrator is loaded whole and its callees
    # record no signature, so the cache must be empty: this costs one full compile, ~1 min.)
    import os
    import subprocess
    import sys

    env = os.environ | {"NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    done = subprocess.run([sys.executable, "-c", _REAL_SIGNATURES], capture_output=True,
                          text=True, check=True, env=env)  # fmt: skip
    rows = [line.split() for line in done.stdout.split("\n") if line.strip()]
    assert len(rows) == len(ros.shared_kernel_signatures())
    drifted = [f"{part} {name}" for part, name, ok in rows if ok != "True"]
    assert not drifted, drifted


@pytest.mark.parametrize("helper", ["0", "1"])
def test_warm_up_with_and_without_the_helper_gives_the_same_trial(monkeypatch, helper):
    monkeypatch.setenv("VEXATLAB_COMPILE_HELPER", helper)
    warm_up()
    spec = registry.get("hill")
    p = spec.default_parameters("elastic")
    op = operating_point("hill", p, "elastic", 5.0)
    t = np.linspace(0.0, 0.05, 51)
    lp = op.path_length_m + 1e-4 * np.sin(2 * np.pi * 20 * t)
    dlp = 1e-4 * 2 * np.pi * 20 * np.cos(2 * np.pi * 20 * t)
    a = simulate("hill", p, t, lp, dlp, op.excitation, tendon="elastic")
    # the oracle: the slow scipy Radau path on the same vector field
    b = simulate("hill", p, t, lp, dlp, op.excitation, tendon="elastic", method="scipy",
                 rtol=1e-9, atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(a.tendon_force_N, b.tendon_force_N, rtol=1e-4, atol=1e-6)


def _warm_in_daemon(queue):
    try:
        warm_up()
        queue.put("ok")
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        queue.put(repr(exc))


def test_warm_up_in_a_daemonic_worker_compiles_without_a_helper():
    # Dask and process-pool workers are daemonic and may not start children
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_warm_in_daemon, args=(queue,), daemon=True)
    proc.start()
    result = queue.get(timeout=600)
    proc.join()
    assert result == "ok"
