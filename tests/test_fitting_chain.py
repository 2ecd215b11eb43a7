"""`vexatlab fit all`: the chain reproduces the cat soleus presets (issue 6)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner


def test_fit_all_reproduces_the_presets(tmp_path):
    from vexatlab.cli import main
    from vexatlab.params import MuscleParameters
    from vexatlab.presets import cat_soleus

    res = CliRunner().invoke(
        main, ["fit", "all", "--out", str(tmp_path)]
    )
    assert res.exit_code == 0, res.output
    assert "all fitted values within tolerance" in res.output
    summary = json.loads((tmp_path / "fit_all.json").read_text())
    for tendon, tag in (("elastic", "ET"), ("rigid", "RT")):
        cmp = summary["models"][tendon]["comparison"]
        assert {
            "crossbridge_stiffness_norm",
            "crossbridge_damping_norm",
            "titin_actin_damping_active_max",
            "tendon_damping_linear_s",
        } <= set(cmp)
        for rec in cmp.values():
            assert rec["within_tolerance"] in (True, None), rec
        p = MuscleParameters.from_toml(tmp_path / f"cat_soleus_{tag}.toml")
        ref = cat_soleus(tendon=tendon)
        assert p.sarcomere.crossbridge_stiffness_norm == pytest.approx(
            ref.sarcomere.crossbridge_stiffness_norm, rel=1e-2
        )
        assert p.sarcomere.titin_actin_damping_active_max == pytest.approx(
            ref.sarcomere.titin_actin_damping_active_max, rel=5e-2
        )
        for name in ("passive_length_zero_norm", "passive_length_toe_norm", "passive_k_toe"):
            assert getattr(p.curve_settings, name) == pytest.approx(
                getattr(ref.curve_settings, name), rel=1e-4
            ), (tendon, name)
        assert p.architecture.max_isometric_force_N == ref.architecture.max_isometric_force_N
    assert "passive_force_length" in summary["steps"]
    assert all(len(f["sha256"]) == 64 for f in summary["data_files"])
    for png in (
        "passive_force_length",
        "tendon_damping",
        "titin_geometry",
        "titin_actin_ET",
        "crossbridge_fig12_RT",
    ):
        assert (tmp_path / f"{png}.png").stat().st_size > 1000
