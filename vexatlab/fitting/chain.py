"""The fitting chain of ``main_CreateModels_OuterLoop`` (spec experiments.md (e)): builds the
cat soleus parameter sets from the data and compares them with the presets.

Order, as the reference:

1. maximum isometric force f_o^M and passive force-length f^PE (Herzog & Leonard 2002; the
   elastic-tendon data mapping);
2. tendon damping U (Netti et al. 1996) and titin geometry (Trombitás et al. 1998, Prado et
   al. 2005) — data-only fits;
3. titin-actin damping β_A^PEVK with the bond location Q (Herzog & Leonard 2002 Fig. 7B trial
   3), simulated with the pre-fit ``defaultFelineSoleus`` model carrying the fits above;
4. crossbridge stiffness and damping (Kirsch et al. 1994 Fig. 12 at 5 N) of the model from 3.

The rigid-tendon set refits f^PE so that its passive force along the path matches the
elastic-tendon model's (``calcRigidToElasticTendonForceLengthCurveError``) and otherwise runs
the same chain.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

from vexatlab._io import atomic_write_json, save_png
from vexatlab.provenance import provenance
from vexatlab.refdata import reference_data_record, reference_data_root

__all__ = ["TOLERANCES", "fit_all"]

#: Acceptance tolerance per fitted field (relative): 1 %, β_A^PEVK 5 % (issue 6); the stored
#: Q is informational (it never reaches the titin curves, and the rigid-tendon Q is unpublished:
#: the preset repeats the elastic 0.625).
TOLERANCES: dict[str, float | None] = {
    "titin_actin_damping_active_max": 0.05,
    "pevk_actin_attachment_point": None,
}
DEFAULT_TOLERANCE = 0.01


def _field(p, name: str) -> float:
    for part in ("architecture", "sarcomere", "activation", "curve_settings"):
        obj = getattr(p, part)
        if name in {f.name for f in dataclasses.fields(obj)}:
            return float(getattr(obj, name))
    raise KeyError(name)


def fit_all(
    reference_data: str | Path | None,
    out_dir: str | Path,
    tendons: Sequence[str] = ("elastic", "rigid"),
    echo: Callable[[str], None] = print,
) -> dict:
    """Run the chain; write ``cat_soleus_{ET,RT}.toml``, ``fit_all.json`` and one PNG per step.

    Returns
    -------
    dict
        The JSON summary (``models[tendon]["comparison"]`` holds, per fitted field, the value,
        the preset's value, the relative error and the tolerance).
    """
    from vexatlab.fitting.crossbridge import fit_crossbridge, plot_crossbridge, prefit_parameters
    from vexatlab.fitting.passive_force_length import (
        fit_passive_force_length,
        fit_rigid_tendon_passive,
        plot_passive_force_length,
    )
    from vexatlab.fitting.tendon_damping import fit_tendon_damping, plot_tendon_damping
    from vexatlab.fitting.titin_actin import fit_titin_actin, plot_titin_actin
    from vexatlab.fitting.titin_geometry import fit_titin_geometry, plot_titin_geometry
    from vexatlab.presets import cat_soleus

    root = reference_data_root(reference_data)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, dict] = {}

    def keep(fit) -> None:
        for rec in fit.files:
            files[rec["file"]] = rec

    from vexatlab.fitting.max_isometric_force import fit_max_isometric_force

    echo("fit all: 1/4 maximum isometric force and passive force-length (Herzog & Leonard 2002)")
    fiso = fit_max_isometric_force(root)
    keep(fiso)
    passive = fit_passive_force_length(root)
    keep(passive)
    save_png(plot_passive_force_length(passive), out / "passive_force_length.png")
    echo("fit all: 2/4 tendon damping (Netti 1996) and titin geometry (Trombitas 1998)")
    damping = fit_tendon_damping(root)
    keep(damping)
    save_png(plot_tendon_damping(damping), out / "tendon_damping.png")
    titin = fit_titin_geometry(root)
    keep(titin)
    save_png(plot_titin_geometry(titin), out / "titin_geometry.png")

    summary: dict = {
        "fit": "all",
        "inputs": {
            "reference_data": reference_data_record(reference_data),
            "tendons": list(tendons),
        },
        "steps": {
            "passive_force_length": passive.to_dict(),
            "tendon_damping": damping.to_dict(),
            "titin_geometry": titin.to_dict(),
        },
        "models": {},
        "notes": [
            "titin curves keep Q = 0.5 while the fitted Q is stored (reference behaviour, "
            "spec model.md §8 item 1)",
        ],
    }
    for tendon in tendons:
        tag = "ET" if tendon == "elastic" else "RT"
        updates: dict[str, float] = dict(fiso.parameter_updates())
        if tendon == "elastic":
            updates.update(passive.parameter_updates())
        else:
            rt = fit_rigid_tendon_passive(passive)
            summary["steps"]["passive_force_length_rigid_tendon"] = rt.to_dict()
            updates.update(rt.parameter_updates())
        updates.update(damping.parameter_updates())
        updates.update(titin.parameter_updates("cat"))
        prefit = prefit_parameters(tendon).replace(**updates)
        echo(f"fit all: 3/4 titin-actin damping and Q ({tendon} tendon; ~20 simulations)")
        ta = fit_titin_actin(root, tendon=tendon, params=prefit, fit_q=True)
        keep(ta)
        save_png(plot_titin_actin(ta), out / f"titin_actin_{tag}.png")
        updates.update(ta.parameter_updates())
        echo(f"fit all: 4/4 crossbridge (Kirsch 1994 Fig. 12, {tendon} tendon)")
        hl_fitted = prefit.replace(**ta.parameter_updates())
        xb = fit_crossbridge(root, tendon=tendon, figure="fig12", params=hl_fitted)
        keep(xb)
        save_png(plot_crossbridge(xb), out / f"crossbridge_fig12_{tag}.png")
        updates.update(xb.parameter_updates())
        preset = cat_soleus(tendon=tendon, fit="fig12", model="vexat")
        fitted = preset.replace(**updates).replace(
            name=f"cat soleus VEXAT {tag} (fitted by vexatlab fit all)",
            notes="vexatlab fit all: " + ", ".join(sorted(updates)),
        )
        toml = out / f"cat_soleus_{tag}.toml"
        fitted.to_toml(toml)
        comparison = {}
        for name, value in updates.items():
            ref = _field(preset, name)
            tol = TOLERANCES.get(name, DEFAULT_TOLERANCE)
            rel = (value - ref) / abs(ref) if ref else float("inf")
            comparison[name] = {
                "field": name,
                "fitted": value,
                "preset": ref,
                "relative_error": rel,
                "tolerance": tol,
                "within_tolerance": None if tol is None else abs(rel) <= tol,
            }
        summary["models"][tendon] = {
            "toml": str(toml),
            "comparison": comparison,
            "titin_actin": ta.to_dict(),
            "crossbridge": xb.to_dict(),
        }
    summary["data_files"] = list(files.values())
    summary["versions"] = provenance()
    atomic_write_json(out / "fit_all.json", summary)
    return summary
