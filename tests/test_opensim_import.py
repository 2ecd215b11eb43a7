"""`muscle from-opensim` is faithful (issue 12): OpenSim-written fixtures, OpenSim's static
equilibria as the oracle, and every property that changes a simulation carried or refused.

The fixtures (``tests/fixtures/opensim/*.osim``) and ``opensim_static.json`` were written by
OpenSim 4.6 itself (``make_millard_degroote_models.py``): for each muscle, tendon force and
fibre length at OpenSim's static equilibrium over a grid of activations and path lengths.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import degroote2016 as D
from vexatlab.models import hill as H
from vexatlab.models import registry
from vexatlab.muscle_io import OsimError, muscle_parameters_from_osim
from vexatlab.params import MuscleParameters

HERE = Path(__file__).parent / "fixtures" / "opensim"
STATIC = json.loads((HERE / "opensim_static.json").read_text())["muscles"]


def _static(params, a: float, lp: float) -> tuple[float, float]:
    """(tendon force [N], fibre length [m]) of vexatlab's static equilibrium: the first sample
    of a trial held at the path length (``simulate`` starts from ``Model.initial_state``)."""
    import numpy as np

    from vexatlab.models import registry
    from vexatlab.simulate import simulate

    t = np.array([0.0, 1e-3])
    model = registry.model_of(params)
    sim = simulate(model, params, t, np.full(2, lp), np.zeros(2), excitation=a,
                   tendon=getattr(params, "tendon", "elastic"))  # fmt: skip
    return float(sim.tendon_force_N[0]), float(sim.outputs["fiber_length_m"][0])


@pytest.mark.parametrize("name", sorted(STATIC))
def test_static_force_matches_opensim(name):
    params, record = muscle_parameters_from_osim(HERE / f"{name}.osim", name)
    assert not record.unmapped
    for row in STATIC[name]:
        force, fiber = _static(params, row["activation"], row["path_length_m"])
        assert force == pytest.approx(row["tendon_force_N"], rel=1e-6, abs=1e-12), row
        assert fiber == pytest.approx(row["fiber_length_m"], rel=1e-6), row


def test_every_simulation_property_is_carried(tmp_path):
    out = tmp_path / "m.toml"
    osim = str(HERE / "millard_damping_001.osim")
    args = ["muscle", "from-opensim", osim, "--muscle", "millard_damping_001", "--out", str(out)]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    p = MuscleParameters.from_toml(out)
    # the damping the trial runs with is the file's 0.01; another value is refused, not used
    packed = registry.get("hill").pack(p, "elastic")
    assert packed.constants[H.H_BETA] == 0.01
    with pytest.raises(ValueError, match="differs from this OpenSim muscle's own"):
        registry.get("hill").pack(p, "elastic", fiber_damping=0.1)
    from vexatlab.models import ModelError
    from vexatlab.simulate import simulate

    t = np.linspace(0.0, 0.01, 21)
    lp = np.full_like(t, STATIC["millard_damping_001"][2]["path_length_m"])
    with pytest.raises(ModelError, match="fiber_damping = 0.1 differs"):
        simulate("hill", p, t, lp, np.zeros_like(t), excitation=0.2, hill_fiber_damping=0.1)
    # the omitted tendon strain is OpenSim's default, not the cat's
    assert p.architecture.tendon_strain_at_one_norm_force == 0.049
    custom, _ = muscle_parameters_from_osim(HERE / "millard_custom.osim", "millard_custom")
    assert custom.activation.minimum_activation == 0.02
    packed = registry.get("hill").pack(custom, "elastic")
    assert packed.constants[H.H_AMIN] == 0.02 and packed.has_activation_state
    assert custom.opensim.fiber_force_length.stiffness_at_one_norm_force == 4.5


def _edit(tmp_path: Path, name: str, old: str, new: str) -> Path:
    text = (HERE / f"{name}.osim").read_text()
    assert old in text
    f = tmp_path / f"{name}.osim"
    f.write_text(text.replace(old, new, 1))
    return f


def test_activation_dynamics_switch_is_carried(tmp_path):
    f = _edit(
        tmp_path,
        "millard_custom",
        "<fiber_damping>",
        "<ignore_activation_dynamics>true</ignore_activation_dynamics><fiber_damping>",
    )
    p, _ = muscle_parameters_from_osim(f, "millard_custom")
    assert p.opensim.ignore_activation_dynamics is True
    packed = registry.get("hill").pack(p, "elastic")
    assert not packed.has_activation_state and packed.activation.minimum_activation == 0.02
    from vexatlab.simulate import simulate

    t = np.linspace(0.0, 0.2, 401)
    lp = np.full_like(t, STATIC["millard_custom"][2]["path_length_m"])
    sim = simulate("hill", p, t, lp, np.zeros_like(t), excitation=0.3)
    force, _ = _static(p, 0.3, float(lp[0]))
    assert sim.tendon_force_N[-1] == pytest.approx(force, rel=1e-9)


@pytest.mark.parametrize(
    ("name", "old", "new", "match"),
    [
        ("millard_custom", "<fiber_damping>", "<appliesForce>false</appliesForce><fiber_damping>",
         "appliesForce = false"),
        ("millard_custom", "<max_control>1</max_control>", "<max_control>0.5</max_control>",
         "max_control = 0.5"),
        ("degroote_cat", "<activation_time_constant>",
         "<ignore_passive_fiber_force>true</ignore_passive_fiber_force><activation_time_constant>",
         "ignore_passive_fiber_force = true"),
        ("degroote_cat", "<activation_time_constant>",
         "<ignore_activation_dynamics>true</ignore_activation_dynamics>"
         "<activation_time_constant>", "ignore_activation_dynamics = true"),
    ],
)  # fmt: skip
def test_a_property_that_cannot_be_mapped_is_an_error(tmp_path, name, old, new, match):
    f = _edit(tmp_path, name, old, new)
    with pytest.raises(OsimError, match=match):
        muscle_parameters_from_osim(f, name)
    _, record = muscle_parameters_from_osim(f, name, allow_unmapped=True)
    assert record.unmapped


def test_bad_curve_property_names_it(tmp_path):
    f = _edit(
        tmp_path,
        "millard_custom",
        "<isometric_slope>6</isometric_slope>",
        "<isometric_slope>0.5</isometric_slope>",
    )
    with pytest.raises(OsimError, match="isometric_slope = 0.5 is outside the allowed range"):
        muscle_parameters_from_osim(f, "millard_custom")
    f = _edit(
        tmp_path,
        "millard_custom",
        "<isometric_slope>6</isometric_slope>",
        "<isometric_slopes>6</isometric_slopes>",
    )
    with pytest.raises(OsimError, match="<isometric_slopes> that OpenSim's ForceVelocityCurve"):
        muscle_parameters_from_osim(f, "millard_custom")


def test_degroote_import_is_the_degroote_model(tmp_path):
    out = tmp_path / "dg.toml"
    res = CliRunner().invoke(main, ["muscle", "from-opensim", str(HERE / "degroote_cat.osim"),
                                    "--muscle", "degroote_cat", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    p = registry.load_parameters(out)
    assert registry.model_of(p) == "degroote2016"
    preset = D.MODEL.presets["cat-soleus-kbr1994"]()
    for field in ("max_isometric_force_N", "optimal_fiber_length_m", "tendon_slack_length_m",
                  "tendon_strain_at_one_norm_force", "activation_time_constant_s"):  # fmt: skip
        assert getattr(p, field) == getattr(preset, field)


def test_simulate_refuses_a_damping_other_than_the_files(tmp_path):
    out = tmp_path / "m.toml"
    p, _ = muscle_parameters_from_osim(HERE / "millard_damping_001.osim", "millard_damping_001")
    p.to_toml(out)
    args = ["simulate", "--model", "hill", "--params", str(out), "--hill-fiber-damping", "0.1",
            "--out", str(tmp_path / "s")]  # fmt: skip
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2 and "differs from the parameter file's" in res.output


def test_a_slack_tendon_gives_zero_stiffness_not_a_crash():
    """OpenSim's tendon curve has zero slope below slack: the series stiffness is 0 there."""
    p, _ = muscle_parameters_from_osim(HERE / "millard_custom.osim", "millard_custom")
    from vexatlab.simulate import simulate

    t = np.linspace(0.0, 0.1, 201)
    lp = np.full_like(t, 0.05)  # fibre near ℓo and the tendon below its slack length
    sim = simulate("hill", p, t, lp, np.zeros_like(t), excitation=0.3)
    k = sim.outputs["musculotendon_stiffness_N_per_m"]
    assert np.all(np.isfinite(k)) and np.all(k == 0.0)


def test_curves_of_an_opensim_muscle_are_its_own(tmp_path):
    """`vexatlab curves` on an OpenSim muscle tabulates the curves it has (not the VEXAT
    model's titin, ECM or calibrated curves, which it does not use)."""
    import pandas as pd

    from vexatlab.params.opensim import OPENSIM_CURVE_NAMES

    params, _ = muscle_parameters_from_osim(HERE / "millard_custom.osim", "millard_custom")
    src = tmp_path / "m.toml"
    params.to_toml(src)
    res = CliRunner().invoke(main, ["curves", "--params", str(src), "--out", str(tmp_path / "c")])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(tmp_path / "c" / "curves.csv")
    assert set(table["curve"]) == set(OPENSIM_CURVE_NAMES)
    fv = table[table["curve"] == "force_velocity"]
    i = int(np.argmin(np.abs(fv["x"].to_numpy())))
    assert fv["slope"].iloc[i] == pytest.approx(6.0, rel=1e-6)  # the file's isometric_slope


def test_degroote_activation_smoothing_is_carried(tmp_path):
    """OpenSim's tanh steepness is carried with OpenSim's activation rule (it was refused as
    unmapped while vexatlab ran its own rule)."""
    f = _edit(tmp_path, "degroote_cat", "<activation_time_constant>",
              "<activation_dynamics_smoothing>5</activation_dynamics_smoothing>"
              "<activation_time_constant>")  # fmt: skip
    p, record = muscle_parameters_from_osim(f, "degroote_cat")
    assert not record.unmapped
    assert p.activation_dynamics == "opensim" and p.activation_dynamics_smoothing == 5.0
