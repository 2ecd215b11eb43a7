"""``vexatlab curves``: outputs, formats and the one-line errors with exit status 2."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.params import CURVE_NAMES, MuscleParameters
from vexatlab.presets import cat_soleus


def _run(*args: str):
    return CliRunner().invoke(main, ["curves", *args], catch_exceptions=False)


@pytest.mark.parametrize("preset", ["cat-soleus-elastic", "rabbit-psoas-wlc"])
def test_curves_writes_csv_png_manifest(tmp_path, preset):
    out = tmp_path / "out"
    r = _run("--preset", preset, "--out", str(out))
    assert r.exit_code == 0, r.output
    df = pd.read_csv(out / "curves.csv")
    assert list(df.columns) == ["curve", "x", "value", "slope"]
    assert tuple(df.curve.unique()) == CURVE_NAMES
    p = MuscleParameters.from_toml(out / "params.toml")
    for name, g in df.groupby("curve"):
        assert len(g) >= 400
        lo, hi = sorted(p.curves[name].x_end)
        w = hi - lo
        assert g.x.min() == pytest.approx(lo - 0.1 * w) and g.x.max() == pytest.approx(hi + 0.1 * w)
        np.testing.assert_allclose(g.value, p.curves[name](g.x.to_numpy()), rtol=1e-15)
        np.testing.assert_allclose(g.slope, p.curves[name](g.x.to_numpy(), der=1), rtol=1e-15)
    png = (out / "curves.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20000
    manifest = json.loads((out / "curves_manifest.json").read_text())
    assert manifest["preset"] == preset and manifest["points_per_curve"] == 401
    assert set(manifest["units"]) >= set(CURVE_NAMES)
    assert not list(out.glob(".*.tmp"))


def test_curves_from_params_file(tmp_path):
    p = cat_soleus("rigid").replace(name="my set")
    path = tmp_path / "p.toml"
    p.to_toml(path)
    r = _run("--params", str(path), "--out", str(tmp_path / "o"), "--points", "500")
    assert r.exit_code == 0, r.output
    df = pd.read_csv(tmp_path / "o" / "curves.csv")
    assert (df.groupby("curve").size() == 500).all()
    assert MuscleParameters.from_toml(tmp_path / "o" / "params.toml") == p


def _one_line_error(r) -> str:
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.startswith("Error")]
    assert len(lines) == 1
    return lines[0]


def test_bad_preset(tmp_path):
    line = _one_line_error(_run("--preset", "frog", "--out", str(tmp_path)))
    assert "frog" in line and "cat-soleus-elastic" in line


def test_preset_and_params_exclusive(tmp_path):
    path = tmp_path / "p.toml"
    cat_soleus().to_toml(path)
    line = _one_line_error(_run("--preset", "cat-soleus-rigid", "--params", str(path),
                                "--out", str(tmp_path)))
    assert "either --preset or --params" in line


def test_missing_params_file(tmp_path):
    line = _one_line_error(_run("--params", str(tmp_path / "nope.toml"), "--out", str(tmp_path)))
    assert "nope.toml" in line and "does not exist" in line


def test_invalid_params_file(tmp_path):
    path = tmp_path / "bad.toml"
    cat_soleus().to_toml(path)
    content = path.read_text().replace("pennation_angle_rad = 0.12217304763960307",
                                       "pennation_angle_rad = 2.0")
    path.write_text(content)
    line = _one_line_error(_run("--params", str(path), "--out", str(tmp_path / "o")))
    assert "pennation_angle_rad = 2.0 is outside the allowed range" in line
    path.write_text("not [toml")
    line = _one_line_error(_run("--params", str(path), "--out", str(tmp_path / "o")))
    assert "not valid TOML" in line


def test_too_few_points_and_missing_out(tmp_path):
    _one_line_error(_run("--points", "10", "--out", str(tmp_path)))
    line = _one_line_error(_run("--preset", "cat-soleus-elastic"))
    assert "--out" in line


def test_out_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    _one_line_error(_run("--out", str(f)))


def test_curves_of_a_closed_form_model(tmp_path):
    """`curves --model degroote2016`: the four curves under the presets' role names, with
    slopes that are the derivative of the values (checked by finite differences)."""
    from vexatlab.models import degroote2016 as D

    out = tmp_path / "dg"
    res = CliRunner().invoke(main, ["curves", "--model", "degroote2016", "--preset",
                                    "cat-soleus-kbr1994", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "curves.csv")
    assert list(table.columns) == ["curve", "x", "value", "slope"]
    names = {"active_force_length", "fiber_force_length", "force_velocity", "tendon_force_length"}
    assert set(table["curve"]) == names
    p = D.MODEL.presets["cat-soleus-kbr1994"]()
    fv = table[table["curve"] == "force_velocity"]
    assert fv["x"].min() < -1.0 and fv["x"].max() > 1.0  # over v/v_max, past both ends
    i = int(np.argmin(np.abs(fv["x"].to_numpy())))
    assert fv["value"].iloc[i] == pytest.approx(D.force_velocity(fv["x"].iloc[i])[0], rel=1e-15)
    for name in names:
        part = table[table["curve"] == name]
        x, v, s = part["x"].to_numpy(), part["value"].to_numpy(), part["slope"].to_numpy()
        fd = np.gradient(v, x)
        inner = slice(2, -2)
        assert np.max(np.abs(fd[inner] - s[inner])) < 1e-3 * max(1.0, np.max(np.abs(s))), name
    ft = table[table["curve"] == "tendon_force_length"]
    at_one = float(np.interp(1.0 + p.tendon_strain_at_one_norm_force, ft["x"], ft["value"]))
    assert at_one == pytest.approx(1.0, abs=1e-4)  # f^T = 1 at the strain at one norm. force
    manifest = json.loads((out / "curves_manifest.json").read_text())
    assert manifest["model"] == "degroote2016" and (out / "curves.png").stat().st_size > 0
    res = CliRunner().invoke(main, ["curves", "--model", "spring-damper", "--out", str(out)])
    assert res.exit_code == 2 and "has no curves" in res.output
    res = CliRunner().invoke(main, ["curves", "--model", "degroote2016", "--preset", "x",
                                    "--out", str(out)])  # fmt: skip
    assert res.exit_code == 2 and "opensim-defaults" in res.output


def test_curves_of_the_ehtm(tmp_path):
    """`curves --model ehtm`: F_isom, F_PEE, F_SEE and the CE force-velocity relation, with
    analytic slopes equal to the values' finite-difference derivative away from the model's
    kinks (ℓ_opt, the PEE's rest length, v = 0, the SEE's linear transition)."""
    from vexatlab.models import ehtm as E

    out = tmp_path / "e"
    res = CliRunner().invoke(main, ["curves", "--model", "ehtm", "--out", str(out)])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "curves.csv")
    p = E.MODEL.default_parameters("elastic")
    c = E.pack_constants(p)
    kinks = {
        "active_force_length": [1.0],
        "fiber_force_length": [c[E.C_LPEE0] / c[E.C_LOPT]],
        "force_velocity": [0.0],
        "tendon_force_length": [c[E.C_LSEENLL] / c[E.C_LSEE0], 1.0],
    }
    for name, at in kinks.items():
        part = table[table["curve"] == name]
        x, v, s = part["x"].to_numpy(), part["value"].to_numpy(), part["slope"].to_numpy()
        h = x[1] - x[0]
        far = np.all([np.abs(x - k) > 3 * h for k in at], axis=0)
        # the slope column: a fine central difference of the model's own value function
        fn = {f.name: f for f in E.MODEL.curve_functions(p)}[name]
        step = 1e-7
        for xi, si in zip(x[far][::7], s[far][::7], strict=True):
            fd = (fn.evaluate(xi + step)[0] - fn.evaluate(xi - step)[0]) / (2 * step)
            assert abs(fd - si) < 1e-5 * max(1.0, abs(si)), (name, xi)
        # and the value column is that function
        assert np.allclose(v, [fn.evaluate(xi)[0] for xi in x], rtol=1e-15, atol=0.0)
    fv = table[table["curve"] == "force_velocity"]
    assert np.interp(0.0, fv["x"], fv["value"]) == pytest.approx(1.0, abs=1e-9)
    assert np.interp(-1.0, fv["x"], fv["value"]) == pytest.approx(0.0, abs=2e-3)  # v_max
    fl = table[table["curve"] == "active_force_length"]
    assert fl["value"].max() == pytest.approx(1.0, abs=1e-4)


def test_curves_model_must_match_the_set(tmp_path):
    """`--model hill` with a VEXAT preset is an error, not the VEXAT set's curves."""
    res = CliRunner().invoke(main, ["curves", "--model", "hill", "--out", str(tmp_path / "c")])
    assert res.exit_code == 2 and "the parameter set is for 'vexat'" in res.output
    src = tmp_path / "h.toml"
    cat_soleus(model="hill").to_toml(src)
    res = CliRunner().invoke(main, ["curves", "--model", "hill", "--params", str(src),
                                    "--out", str(tmp_path / "c")])  # fmt: skip
    assert res.exit_code == 0, res.output
