"""The spring-damper model: the model contract's worked example, and an end-to-end check of
the identification pipeline (its stiffness and damping are known exactly)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import ModelError, registry
from vexatlab.models.spring_damper import SpringDamperParameters
from vexatlab.simulate import simulate

K_N_PER_M, B_NS_PER_M = 3712.0, 13.7


def _params(**kw):
    return SpringDamperParameters(
        name="test spring", stiffness_N_per_m=K_N_PER_M, damping_Ns_per_m=B_NS_PER_M,
        force_offset_N=1.5, rest_length_m=0.05, **kw,
    )  # fmt: skip


def test_registered_with_its_contract():
    m = registry.get("spring-damper")
    assert "spring-damper" in registry.names()
    assert m.tendons == ("rigid",)
    assert m.state_names("rigid") == ()
    assert not m.has_activation_dynamics
    assert m.parameter_type is SpringDamperParameters


def test_force_is_the_linear_law_on_any_path():
    """F = F0 + K (ℓ^P − ℓ0) + B ℓ̇^P exactly, with K and B as its impedance outputs."""
    p = _params()
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 0.5, 101)
    lp = 0.05 + 1e-3 * rng.standard_normal(t.size)
    v = 1e-2 * rng.standard_normal(t.size)
    r = simulate("spring-damper", p, t, lp, v, 0.0)
    expected = 1.5 + K_N_PER_M * (lp - 0.05) + B_NS_PER_M * v
    np.testing.assert_allclose(r.tendon_force_N, expected, rtol=1e-14, atol=1e-12)
    assert np.all(r.outputs["musculotendon_stiffness_N_per_m"] == K_N_PER_M)
    assert np.all(r.outputs["musculotendon_damping_Ns_per_m"] == B_NS_PER_M)
    assert r.states.shape == (t.size, 0)
    # the scipy oracle path runs the same vector field
    r2 = simulate("spring-damper", p, t, lp, v, 0.0, method="scipy")
    np.testing.assert_array_equal(r2.tendon_force_N, r.tendon_force_N)


def test_wrong_parameters_and_tendon_are_clear_errors():
    from vexatlab.presets import cat_soleus

    t = np.linspace(0.0, 0.1, 11)
    with pytest.raises(ModelError, match="takes SpringDamperParameters"):
        simulate("spring-damper", cat_soleus(), t, np.full(11, 0.05), np.zeros(11), 0.0)
    with pytest.raises(ModelError, match="tendon = 'elastic'"):
        simulate("spring-damper", _params(), t, np.full(11, 0.05), np.zeros(11), 0.0,
                 tendon="elastic")  # fmt: skip
    with pytest.raises(ValueError, match=r"stiffness_N_per_m = -1.0 .*\(0.0, inf\)"):
        _params().__class__(stiffness_N_per_m=-1.0)


def test_toml_round_trip_and_registry_loader(tmp_path):
    p = _params()
    path = tmp_path / "sd.toml"
    p.to_toml(path)
    assert registry.load_parameters(path) == p
    path.write_text(path.read_text().replace("damping_Ns_per_m", "dampingg"))
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['dampingg'\]"):
        registry.load_parameters(path)


def test_models_command_lists_and_shows_it():
    runner = CliRunner()
    r = runner.invoke(main, ["models", "list", "--json"])
    assert r.exit_code == 0, r.output
    names = [m["name"] for m in json.loads(r.output)]
    assert names[:2] == ["vexat", "hill"] and "spring-damper" in names
    r = runner.invoke(main, ["models", "show", "spring-damper"])
    assert r.exit_code == 0, r.output
    assert "stiffness_N_per_m" in r.output and "[N/m]" in r.output and "[N·s/m]" in r.output
    r = runner.invoke(main, ["models", "show", "nope"])
    assert r.exit_code == 2 and "registered models: vexat, hill, spring-damper" in r.output


def test_models_template_writes_a_loadable_file(tmp_path):
    runner = CliRunner()
    out = tmp_path / "sd.toml"
    r = runner.invoke(main, ["models", "template", "spring-damper", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert registry.load_parameters(out) == SpringDamperParameters()
    r = runner.invoke(main, ["models", "template", "spring-damper", "--out", str(out)])
    assert r.exit_code == 2 and "exists" in r.output
    vexat = tmp_path / "v.toml"
    args = ["models", "template", "vexat", "--tendon", "rigid", "--out", str(vexat)]
    r = runner.invoke(main, args)
    assert r.exit_code == 0, r.output
    assert registry.load_parameters(vexat).tendon == "rigid"


def _study(tmp_path, variant):
    path = tmp_path / "sd.toml"
    _params().to_toml(path)
    out = tmp_path / variant
    r = CliRunner().invoke(
        main,
        ["study", "kirsch1994", "--out", str(out), "--models", "spring-damper", "--tendons",
         "rigid", "--params", str(path), "--forces-n", "2.5,8.5", "--no-progress",
         "--jobs", "1", "--variant", variant],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 2 * 9 and set(trials["status"]) == {"ok"}
    assert "spring-damper" in set(pd.read_csv(out / "summary.csv")["model"])
    k_err = trials["stiffness_N_per_m"].to_numpy() / K_N_PER_M - 1.0
    b_err = trials["damping_Ns_per_m"].to_numpy() / B_NS_PER_M - 1.0
    return trials, k_err, b_err


def test_kirsch_study_recovers_k_and_b_in_every_cell(tmp_path):
    """The whole Kirsch pipeline (operating point, waveforms, simulation, Welch H1, band, fit)
    on a model whose K and B are known, with the paper's protocol (true spectral derivative):
    identified within 0.5 % at every amplitude and bandwidth, at two forces (measured: K within
    0.06 %, B within 0.1 %)."""
    _, k_err, b_err = _study(tmp_path, "paper")
    assert np.max(np.abs(k_err)) < 5e-3, k_err
    assert np.max(np.abs(b_err)) < 5e-3, b_err


def test_reference_variant_biases_damping_by_its_shifted_derivative(tmp_path):
    """The reference protocol drives the path velocity with its one-bin-shifted spectral
    derivative (spec kirsch1994), so ℓ̇^P is i·2π·f_(k+1)·X(f_k) rather than i·2π·f_k·X(f_k):
    a spring-damper's force then looks like a damping B·f_(k+1)/f_k > B, so B is identified
    high, most in the 15 Hz band (whose bins are the fewest and lowest) and least at 90 Hz,
    and K is unaffected. Measured: B +1.73 / +1.06 / +0.37 % at 15 / 35 / 90 Hz, the same at
    every amplitude and force (the model is linear); K within 0.06 %."""
    trials, k_err, b_err = _study(tmp_path, "reference")
    assert np.max(np.abs(k_err)) < 5e-3, k_err
    by_bw = {bw: b_err[trials["bandwidth_hz"].to_numpy() == bw] for bw in (15, 35, 90)}
    assert np.all(b_err > 0.0)
    assert np.all(by_bw[15] > by_bw[35]) and np.all(by_bw[35] > by_bw[90])
    assert np.max(b_err) < 0.02
    # a linear model: the bias belongs to the waveform, not to the operating point
    for errs in by_bw.values():
        np.testing.assert_allclose(errs, errs[0], rtol=1e-6)


def test_study_checks_the_params_file_and_tendons_before_any_trial(tmp_path):
    """A spring-damper file cannot parameterise VEXAT (exit 2 before any trial or folder), a
    model without the requested tendon is named, and a skipped tendon variant is said."""
    sd = tmp_path / "sd.toml"
    _params().to_toml(sd)
    out = tmp_path / "never"
    runner = CliRunner()
    r = runner.invoke(main, ["study", "kirsch1994", "--out", str(out), "--models",
                             "vexat,spring-damper", "--params", str(sd)])  # fmt: skip
    assert r.exit_code == 2 and "cannot parameterise model 'vexat'" in r.output
    assert not out.exists()
    r = runner.invoke(main, ["study", "kirsch1994", "--out", str(out), "--models",
                             "spring-damper", "--tendons", "elastic"])  # fmt: skip
    assert r.exit_code == 2 and "has none of the tendons elastic" in r.output
    assert not out.exists()
