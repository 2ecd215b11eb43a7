"""The Kirsch 1.6 mm / 90 Hz trial of a cat soleus Thelen2003Muscle: vexatlab's ``thelen2003``
against OpenSim 4.6's forward integration.

Usage (OpenSim is not a dependency)::

    pip install opensim            # in a virtual environment with vexatlab installed
    python benchmarks/thelen_opensim_kirsch.py [--target-N 5.0] [--out result.json]

The muscle (:func:`vexatlab.models.thelen2003.cat_soleus_kbr1994`) is written by ``vexatlab
muscle to-opensim``, loaded by OpenSim and imported back by ``muscle from-opensim`` (so both
tools run the same file); then the trial of ``benchmarks/opensim_import_cases.py``
(:func:`kirsch_trial`: the Kirsch 1.6 mm/90 Hz perturbation on a natural cubic spline of the
path about the operating point, constant excitation, OpenSim at integrator accuracy 1e-9)
compares the tendon forces: the RMS difference as a fraction of the response RMS, and the
stiffness and damping the Kirsch analysis fits to each.

Measured (OpenSim 4.6-2026-06-22-85aaf64, 5 N hold, excitation 0.2345): RMS difference
2.93e-4 of the response RMS (2.94 N); K 3440.96 vs 3439.63 N/m (+3.9e-4), B 13.3967 vs
13.3962 Ns/m (+3.8e-5); both tendons go slack at the trough (minimum force 0 N in both);
OpenSim's integration took 9.4 s.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import opensim_import_cases as cases  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target-N", type=float, default=cases.TARGET_FORCE_N)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    import opensim as osim
    from click.testing import CliRunner

    from vexatlab.cli import main as cli
    from vexatlab.models import thelen2003 as T

    osim.Logger.setLevelString("warn")
    cases.TARGET_FORCE_N = args.target_N
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = tmp / "cat.toml"
        T.cat_soleus_kbr1994().to_toml(src)
        osim_file = tmp / "thelen_cat.osim"
        res = CliRunner().invoke(cli, ["muscle", "to-opensim", str(src), "--out", str(osim_file),
                                       "--muscle-name", "thelen_cat"])  # fmt: skip
        if res.exit_code != 0:
            raise SystemExit(f"to-opensim failed: {res.output}")
        params, _out = cases.import_file(osim_file, "thelen_cat", tmp / "imported.toml")
        result = cases.kirsch_trial(osim, osim_file, "thelen_cat", params, "elastic",
                                    "thelen2003")  # fmt: skip
    result["opensim_version"] = osim.GetVersion()
    print(json.dumps(result, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
