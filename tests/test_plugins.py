"""Models from outside the package: no silent dispatch, ``--model-file``, entry points, worker
processes, cache keys, and the example plugin's closed-form impedance through the Kirsch study."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import types
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import ModelError, plugins, registry
from vexatlab.models.spring_damper import SpringDamper, SpringDamperParameters
from vexatlab.simulate import build_problem, simulate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_DIR = ROOT / "examples" / "plugins"
EXAMPLE = EXAMPLE_DIR / "vexatlab_sls" / "model.py"


@pytest.fixture(scope="module")
def sls():
    """The example plugin registered from its file (as ``--model-file`` does)."""
    return registry.load_model_file(EXAMPLE)


# ---- no silent dispatch --------------------------------------------------------------------
class _NoKernel(SpringDamper):
    """A model listed in MODELS but given no branch in the compiled dispatch."""

    name = "no-kernel"


def test_a_registered_model_without_a_kernel_is_an_error_before_any_step(monkeypatch):
    monkeypatch.setattr(registry, "MODELS", (*registry.MODELS, _NoKernel()))
    t = np.linspace(0.0, 0.1, 11)
    with pytest.raises(ModelError, match=r"'no-kernel' is registered but has no compiled kernel"):
        simulate("no-kernel", SpringDamperParameters(), t, np.full(11, 0.07), np.zeros(11), 0.0)
    with pytest.raises(ModelError, match="no-kernel"):
        registry.kind("no-kernel")


def test_registering_a_module_without_kernels_is_an_error_naming_the_model():
    module = types.ModuleType("kernel_less_model")
    module.MODEL = _NoKernel()
    with pytest.raises(ModelError, match=r"'no-kernel' .* has no compiled kernel evaluate and "):
        registry.register(module, "a test")
    assert "no-kernel" not in registry.names()


def test_the_compiled_dispatch_writes_nan_for_an_unknown_kind():
    """Even past the Python check, an undispatched kind cannot integrate garbage: the vector
    field is NaN and the integrator stops at its first evaluation."""
    from vexatlab.presets import cat_soleus
    from vexatlab.simulation import rosenbrock as ros

    p = cat_soleus(tendon="elastic", model="hill")
    t = np.linspace(0.0, 0.01, 11)
    op = registry.get("hill").operating_point(p, "elastic", 5.0)
    problem, _ = build_problem("hill", p, t, np.full(11, op.path_length_m), np.zeros(11),
                               op.excitation, tendon="elastic")  # fmt: skip
    y0 = simulate("hill", p, t, np.full(11, op.path_length_m), np.zeros(11), op.excitation,
                  tendon="elastic").states[0]  # fmt: skip
    y0 = np.concatenate([[op.excitation], y0])
    opts = ros.Options(rtol=1e-6, atol=1e-6, max_step_s=1e-3, norm_control=True,
                       max_steps=1000, scheme=ros.SCHEME_RODAS4, output_mode=ros.OUTPUT_STEP,
                       jacobian_mode=ros.JACOBIAN_ANALYTIC)  # fmt: skip
    assert ros.solve(problem, opts, y0, t).status == ros.STATUS_OK
    bad = ros.solve(problem._replace(kind=99), opts, y0, t)
    assert bad.status == ros.STATUS_NOT_FINITE
    assert bad.n_steps == 0


# ---- a model from a file -------------------------------------------------------------------
def test_a_model_file_is_registered_like_a_builtin(sls):
    assert "sls" in registry.names()
    assert registry.get("sls") is sls
    assert registry.origin("sls") == f"--model-file {EXAMPLE.resolve()}"
    assert registry.kind("sls") == registry.KIND_PLUGIN
    assert registry.source_hash("sls") == plugins.module_source_sha256(sys.modules[
        type(sls).__module__])  # fmt: skip
    assert registry.cache_size() >= max(m.cache_size for m in registry.MODELS)
    # registering the same file again is a no-op; another model of a taken name is refused
    assert registry.load_model_file(EXAMPLE) is sls
    module = types.ModuleType("impostor")
    module.MODEL = SpringDamper()
    builtin = sys.modules["vexatlab.models.spring_damper"]
    module.evaluate, module.jacobian, module.__file__ = (builtin.evaluate, builtin.jacobian,
                                                         builtin.__file__)  # fmt: skip
    with pytest.raises(ModelError, match="already registered"):
        registry.register(module, "a test")


def _sls_closed_form(p, t, s0, amp, w):
    """Force of the SLS under s = s0 + amp sin(wt) from its steady initial state (the exact
    solution of x' = r (s - x))."""
    k1, k2, c = (
        p.parallel_stiffness_N_per_m,
        p.maxwell_stiffness_N_per_m,
        p.maxwell_damping_Ns_per_m,
    )
    r = k2 / c
    g = amp * r / (r * r + w * w)
    x = s0 + g * (r * np.sin(w * t) - w * np.cos(w * t)) - amp * w**3 / (r * (r * r + w * w)) * (
        np.exp(-r * t))  # fmt: skip
    s = s0 + amp * np.sin(w * t)
    return p.force_offset_N + k1 * s + k2 * (s - x)


def test_the_plugin_simulates_its_closed_form_and_matches_the_scipy_oracle(sls):
    p = sls.default_parameters("rigid")
    t = np.linspace(0.0, 0.3, 3001)
    w, amp, s0 = 2 * np.pi * 12.0, 1e-3, 2e-3
    lp = p.rest_length_m + s0 + amp * np.sin(w * t)
    v = amp * w * np.cos(w * t)
    r = simulate("sls", p, t, lp, v, 0.0)
    exact = _sls_closed_form(p, t, s0, amp, w)
    np.testing.assert_allclose(r.tendon_force_N, exact, rtol=0, atol=2e-5 * np.ptp(exact))
    oracle = simulate("sls", p, t, lp, v, 0.0, method="scipy", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(r.tendon_force_N, oracle.tendon_force_N, rtol=0,
                               atol=2e-5 * np.ptp(exact))  # fmt: skip
    assert r.solver["n_jacobian_finite_difference"] == 0  # its analytic Jacobian was used


def test_models_list_and_show_include_a_model_file():
    res = CliRunner().invoke(main, ["models", "list", "--json", "--model-file", str(EXAMPLE)])
    assert res.exit_code == 0, res.output
    records = {r["name"]: r for r in json.loads(res.output[res.output.index("[") :])}
    assert records["sls"]["origin"].startswith("--model-file ")
    assert records["sls"]["states"] == {"rigid": ["damper_extension_m"]}
    assert records["vexat"]["origin"] == "built in"
    res = CliRunner().invoke(main, ["models", "show", "sls", "--model-file", str(EXAMPLE)])
    assert res.exit_code == 0, res.output
    assert re.search(r"maxwell_damping_Ns_per_m +20\.0  \[N·s/m\]", res.output)


def test_a_bad_model_file_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "not_a_model.py"
    bad.write_text("X = 1\n")
    res = CliRunner().invoke(main, ["models", "list", "--model-file", str(bad)])
    assert res.exit_code == 2
    assert "defines no MODEL" in res.output


def test_worker_processes_load_the_same_model_files(sls):
    """A process started by this one (spawned, forkserver, a local Dask worker) registers the
    model files of this run from the environment."""
    assert str(EXAMPLE.resolve()) in os.environ[plugins.MODEL_FILES_ENV].split(os.pathsep)
    code = ("from vexatlab.models import registry; "
            "print(registry.origin('sls'), registry.source_hash('sls'))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ), check=True).stdout  # fmt: skip
    assert out.split() == ["--model-file", str(EXAMPLE.resolve()), registry.source_hash("sls")]


# ---- entry points --------------------------------------------------------------------------
def test_an_installed_entry_point_is_registered(tmp_path):
    """An installed distribution's entry point in the group vexatlab.models (a dist-info folder
    on sys.path is what ``pip install`` leaves; importlib.metadata finds it)."""
    info = tmp_path / "vexatlab_sls-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: vexatlab-sls\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("[vexatlab.models]\nsls = vexatlab_sls.model\n")
    env = dict(os.environ)
    env.pop(plugins.MODEL_FILES_ENV, None)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(EXAMPLE_DIR)])
    code = ("from vexatlab.cli import main; "
            "main(['models', 'list', '--json'], standalone_mode=False)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True).stdout  # fmt: skip
    records = {r["name"]: r for r in json.loads(out)}
    assert records["sls"]["origin"] == "entry point sls = vexatlab_sls.model (vexatlab-sls 0.1.0)"


# ---- cache keys ----------------------------------------------------------------------------
def test_a_plugin_source_hash_is_part_of_its_trial_ids(sls, monkeypatch):
    import hashlib

    from vexatlab import study

    spec = {"model": "sls", "tendon": "rigid", "seed": 0}
    tid = study.trial_id(spec, "code")
    monkeypatch.setattr(registry, "source_hash", lambda name: "an edited source")
    assert study.trial_id(spec, "code") != tid
    monkeypatch.undo()
    # a built-in model's trial ids are what they always were (existing caches stay valid)
    builtin = {"model": "vexat", "tendon": "rigid", "seed": 0}
    text = json.dumps({"spec": builtin, "code": "code"}, sort_keys=True, separators=(",", ":"))
    assert study.trial_id(builtin, "code") == hashlib.sha1(text.encode()).hexdigest()[:16]


def test_a_worker_without_the_plugin_refuses_its_trials(sls, monkeypatch):
    from vexatlab import study

    spec = {"model": "sls", "tendon": "rigid"}
    tid = study.trial_id(spec, "code")
    monkeypatch.setattr(registry, "source_hash", lambda name: None)  # a worker without it
    with pytest.raises(RuntimeError, match="does not have the client's version of model 'sls'"):
        study._check_same_trial(spec, tid, "code")


# ---- the proof: the closed-form impedance through the Kirsch study -------------------------
@pytest.fixture(scope="module")
def sls_study(sls, tmp_path_factory):
    out = tmp_path_factory.mktemp("sls_study")
    args = [
        "study",
        "kirsch1994",
        "--models",
        "sls",
        "--tendons",
        "rigid",
        "--forces-n",
        "5",
        "--jobs",
        "1",
        "--no-progress",
        "--out",
        str(out),
        "--model-file",
        str(EXAMPLE),
    ]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    return out


def test_the_study_recovers_the_closed_form_stiffness_and_damping(sls, sls_study):
    """Every trial's K and B against the study's own spring-damper fit (reference objective,
    the trial's band bins) of the closed-form complex stiffness of the model as simulated: the
    path interpolated linearly between the waveform's samples (``sampled_complex_stiffness``;
    measured within 0.14 %). The continuous K*(jω) is not what the samples see at fs = 333 Hz:
    its fit differs from the study's by up to 0.5 % (K) and 9.5 % (B, 90 Hz band)."""
    import perturbations
    import sysid

    module = sys.modules[type(sls).__module__]
    p = sls.default_parameters("rigid")
    time_s = perturbations.reference_waveforms().time_s
    dt_s = float(time_s[1] - time_s[0])
    trials = pd.read_csv(sls_study / "trials.csv")
    assert len(trials) == 9 and set(trials["status"]) == {"ok"}
    worst = 0.0
    for row in trials.itertuples():
        (trace,) = sls_study.rglob(f"{row.trial_id}.npz")
        with np.load(trace) as arr:
            freq, first, last = arr["freq_hz"], *arr["band_index"]
        band = np.arange(first, last + 1)
        assert freq[first] == pytest.approx(row.band_lo_hz)
        assert freq[last] == pytest.approx(row.band_hi_hz)
        H = module.sampled_complex_stiffness_N_per_m(p, freq, dt_s)
        fit = sysid.fit_spring_damper(SimpleNamespace(freq_hz=freq, H=H), band,
                                      objective="reference")  # fmt: skip
        for got, want in ((row.stiffness_N_per_m, fit.stiffness_N_per_m),
                          (row.damping_Ns_per_m, fit.damping_Ns_per_m)):  # fmt: skip
            worst = max(worst, abs(got / want - 1.0))
    assert worst < 0.005, worst


def test_the_sampled_closed_form_is_the_continuous_one_for_fine_samples(sls):
    module = sys.modules[type(sls).__module__]
    p = sls.default_parameters("rigid")
    f = np.array([1.0, 10.0, 50.0])
    np.testing.assert_allclose(module.sampled_complex_stiffness_N_per_m(p, f, 1e-7),
                               module.complex_stiffness_N_per_m(p, f), rtol=1e-5)  # fmt: skip


def test_the_entry_point_and_the_model_file_give_the_same_numbers(sls, sls_study, tmp_path):
    """The same module installed (an entry point) gives the same trials as ``--model-file``."""
    info = tmp_path / "site" / "vexatlab_sls-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: vexatlab-sls\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("[vexatlab.models]\nsls = vexatlab_sls.model\n")
    env = dict(os.environ)
    env.pop(plugins.MODEL_FILES_ENV, None)
    env["PYTHONPATH"] = os.pathsep.join([str(info.parent), str(EXAMPLE_DIR)])
    out = tmp_path / "installed"
    cmd = [sys.executable, "-m", "vexatlab.cli", "study", "kirsch1994", "--models", "sls",
           "--tendons", "rigid", "--forces-n", "5", "--jobs", "1", "--no-progress", "--out",
           str(out)]  # fmt: skip
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    cols = ["amplitude_mm", "bandwidth_hz", "stiffness_N_per_m", "damping_Ns_per_m", "vaf"]
    a = pd.read_csv(sls_study / "trials.csv")[cols]
    b = pd.read_csv(out / "trials.csv")[cols]
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_compare_runs_a_plugin_in_worker_processes(sls, sls_study, tmp_path):
    """``compare`` with a process pool: the workers have the model file's model and give the
    numbers the single-process study gave."""
    out = tmp_path / "cmp"
    args = ["compare", "--protocol", "kirsch1994", "--models", "sls", "--tendons", "rigid",
            "--forces-n", "5", "--jobs", "2", "--no-progress", "--out", str(out),
            "--model-file", str(EXAMPLE)]  # fmt: skip
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    got = pd.read_csv(out / "comparison.csv")
    want = pd.read_csv(sls_study / "trials.csv")
    assert list(got["model"].unique()) == ["sls"] and set(got["status"]) == {"ok"}
    cols = ["stiffness_N_per_m", "damping_Ns_per_m"]
    np.testing.assert_array_equal(got[cols].to_numpy(), want[cols].to_numpy())


def test_the_curve_cache_size_comes_from_the_registered_models(tmp_path):
    """A plugin needing more cache slots than any built-in gets them in every trial (the
    compiled integrator does not freeze a size)."""
    text = EXAMPLE.read_text().replace('"sls"', '"sls-cache"')
    text = text.replace("        out[4] = arm\n", "        out[4] = cache.shape[0]\n")
    text = text.replace("    output_names = OUTPUT_NAMES\n",
                        "    output_names = OUTPUT_NAMES\n    cache_size = 500\n")  # fmt: skip
    path = tmp_path / "sls_cache.py"
    path.write_text(text)
    model = registry.load_model_file(path)
    assert registry.cache_size() >= 500
    t = np.linspace(0.0, 0.05, 51)
    r = simulate("sls-cache", model.default_parameters("rigid"), t, np.full(51, 0.071),
                 np.zeros(51), 0.0)  # fmt: skip
    assert np.all(r.outputs["maxwell_arm_force_N"] == registry.cache_size())


def test_a_broken_entry_point_is_a_warning_and_the_others_stay(tmp_path):
    info = tmp_path / "broken_model-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-model\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[vexatlab.models]\nbroken = broken_model_mod\n")
    (tmp_path / "broken_model_mod.py").write_text("raise RuntimeError('this plugin is broken')\n")
    env = dict(os.environ)
    env.pop(plugins.MODEL_FILES_ENV, None)
    env["PYTHONPATH"] = str(tmp_path)
    code = "from vexatlab.models import registry; print(','.join(registry.names()))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)  # fmt: skip
    assert "vexat" in run.stdout.split(",")
    assert "model plugin entry point broken = broken_model_mod (broken-model 0.1) failed to " \
        "import: RuntimeError: this plugin is broken" in run.stderr  # fmt: skip
