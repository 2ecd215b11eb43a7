"""`muscle to-opensim` (issue 12): the written model is the muscle, read back exactly; what it
cannot represent is refused or reported.

OpenSim itself loads the written files in ``benchmarks/millard_opensim.py`` (static force within
1.1e-8 relative of vexatlab's); here, without OpenSim, the file is checked against the layout of
the OpenSim-written fixtures and read back with the importer.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import degroote2016 as D
from vexatlab.muscle_io import muscle_parameters_from_osim
from vexatlab.muscle_io.opensim_write import OsimExportError, osim_document, write_osim
from vexatlab.presets import cat_soleus

HERE = Path(__file__).parent / "fixtures" / "opensim"


def _paths(el: ET.Element, prefix: str = "") -> set[str]:
    out = set()
    for child in el:
        if isinstance(child.tag, str):
            path = f"{prefix}/{child.tag}"
            out.add(path)
            out |= _paths(child, path)
    return out


@pytest.mark.parametrize(
    ("name", "cls"),
    [
        ("millard_custom", "Millard2012EquilibriumMuscle"),
        ("degroote_cat", "DeGrooteFregly2016Muscle"),
    ],
)
def test_round_trip_is_exact(tmp_path, name, cls):
    params, _ = muscle_parameters_from_osim(HERE / f"{name}.osim", name)
    out = tmp_path / "w.osim"
    export = write_osim(out, params, muscle_name="w")
    assert export.opensim_class == cls
    again, record = muscle_parameters_from_osim(out, "w")
    assert not record.unmapped
    if cls == "DeGrooteFregly2016Muscle":
        assert again == dataclasses.replace(params, name=again.name)
    else:
        assert again.replace(name=params.name, notes=params.notes) == params
    # every element OpenSim wrote for the muscle is one we write (and no element OpenSim lacks)
    fixture = ET.parse(HERE / f"{name}.osim").getroot().find(f".//{cls}")
    ours = ET.parse(out).getroot().find(f".//{cls}")
    skip = ("Appearance", "color")
    theirs_paths = {p for p in _paths(fixture) if not any(s in p for s in skip)}
    assert theirs_paths <= _paths(ours)
    extra = _paths(ours) - theirs_paths
    # what OpenSim left out at its defaults, and we write explicitly
    assert all(
        p.split("/")[1]
        in {
            "ignore_tendon_compliance",
            "ignore_activation_dynamics",
            "maximum_pennation_angle",
            "fiber_damping",
            "active_force_width_scale",
            "passive_fiber_strain_at_one_norm_force",
            "activation_dynamics_smoothing",
            "tendon_compliance_dynamics_mode",
        }
        for p in extra
    ), extra


def test_degroote_round_trip_values(tmp_path):
    p = D.MODEL.presets["cat-soleus-kbr1994"]()
    write_osim(tmp_path / "d.osim", p, muscle_name="d")
    again, _ = muscle_parameters_from_osim(tmp_path / "d.osim", "d")
    for field in (
        "max_isometric_force_N",
        "optimal_fiber_length_m",
        "tendon_slack_length_m",
        "pennation_angle_at_optimal_rad",
        "max_contraction_velocity_lo_per_s",
        "tendon_strain_at_one_norm_force",
        "passive_fiber_strain_at_one_norm_force",
        "active_force_width_scale",
        "fiber_damping",
        "activation_time_constant_s",
        "deactivation_time_constant_s",
    ):
        assert getattr(again, field) == getattr(p, field), field


def test_what_opensim_cannot_represent_is_refused_or_reported(tmp_path):
    with pytest.raises(OsimExportError, match="OpenSim has no class"):
        osim_document(cat_soleus(model="vexat"))
    hill = cat_soleus(model="hill")
    with pytest.raises(OsimExportError, match="--opensim-curves"):
        osim_document(hill)
    _, export = osim_document(hill, opensim_curves=True)
    # the cat's force-velocity slope at 0 is 6.94, OpenSim's default 5: the curves differ
    assert export.curve_differences["force_velocity"] > 0.05
    assert all(v > 0.0 for v in export.curve_differences.values())
    with pytest.raises(OsimExportError, match="muscle name"):
        osim_document(hill, opensim_curves=True, muscle_name="a b")


def test_cli_to_opensim(tmp_path):
    src = tmp_path / "m.toml"
    res = CliRunner().invoke(
        main,
        [
            "muscle",
            "from-opensim",
            str(HERE / "millard_custom.osim"),
            "--muscle",
            "millard_custom",
            "--out",
            str(src),
        ],
    )
    assert res.exit_code == 0, res.output
    out = tmp_path / "m.osim"
    res = CliRunner().invoke(main, ["muscle", "to-opensim", str(src), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.is_file() and out.with_suffix(".json").is_file()
    hill = tmp_path / "cat.toml"
    cat_soleus(model="hill").to_toml(hill)
    res = CliRunner().invoke(
        main, ["muscle", "to-opensim", str(hill), "--out", str(tmp_path / "c.osim")]
    )
    assert res.exit_code == 2 and "--opensim-curves" in res.output
    assert not (tmp_path / "c.osim").exists()
    res = CliRunner().invoke(
        main,
        ["muscle", "to-opensim", str(hill), "--out", str(tmp_path / "c.osim"), "--opensim-curves"],
    )
    assert res.exit_code == 0 and "WARNING force_velocity" in res.output
