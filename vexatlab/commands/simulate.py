"""`vexatlab simulate`: simulate one prescribed-length trial and write its CSV and manifest.

Writes ``DIR/trial.csv`` (one row per output time; column names carry units) and
``DIR/manifest.json`` (every option, the operating point, the excitation, solver settings and
statistics, package versions). Bad input gets a one-line ``Error:`` naming the field, the value
and the allowed range, and exit status 2.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import tempfile
from pathlib import Path

import click
import numpy as np


class _InputError(Exception):
    pass


def _fail(message: str) -> None:
    raise _InputError(message)


def _number(name: str, value, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        _fail(
            f"{name} = {value!r} is not a number; allowed range {_range(lo, hi, lo_open, hi_open)}"
        )
    ok = np.isfinite(v) or (hi == math.inf and v == math.inf and not hi_open)
    ok = ok and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        _fail(f"{name} = {value} is outside the allowed range {_range(lo, hi, lo_open, hi_open)}")
    return v


def _range(lo, hi, lo_open, hi_open) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        _fail(f"{name} = {value!r} is not allowed; allowed values: {', '.join(allowed)}")
    return value


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("vexatlab", "numpy", "scipy", "numba", "pandas", "click"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _load_waveform(path: str, column: str | None, velocity_column: str | None):
    import pandas as pd

    p = Path(path)
    if not p.is_file():
        _fail(f"--waveform = {path!r} is not a readable file")
    try:
        df = pd.read_csv(p)
    except Exception as exc:  # noqa: BLE001 - any parse failure is bad input
        _fail(f"--waveform = {path!r} is not a CSV file ({exc.__class__.__name__})")
    if "time_s" not in df.columns:
        _fail(f"--waveform = {path!r} has no 'time_s' column")
    length_cols = [c for c in df.columns if c.startswith("length_")]
    if column is None:
        if len(length_cols) != 1:
            _fail(
                f"--column is required: {path!r} has length columns {', '.join(length_cols) or '-'}"
            )
        column = length_cols[0]
    if column not in df.columns:
        _fail(f"--column = {column!r} is not in {path!r}; allowed: {', '.join(length_cols) or '-'}")
    t = df["time_s"].to_numpy(dtype=float)
    x = df[column].to_numpy(dtype=float)
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        _fail(f"--waveform: the 'time_s' column of {path!r} must be finite and increasing")
    if not np.all(np.isfinite(x)):
        _fail(f"--column = {column!r} contains NaN or inf")
    if velocity_column is None:
        twin = None
        if column.startswith("length_") and column.endswith("_m"):
            twin = "velocity_" + column[len("length_") :] + "_per_s"
        if twin is not None and twin in df.columns:
            velocity_column = twin
    if velocity_column is not None:
        if velocity_column not in df.columns:
            _fail(f"--velocity-column = {velocity_column!r} is not in {path!r}")
        v = df[velocity_column].to_numpy(dtype=float)
        source = f"column {velocity_column}"
    else:
        from perturbations import spectral_derivative

        fs = (t.size - 1) / (t[-1] - t[0])
        v = spectral_derivative(x, fs)
        source = "spectral derivative of the length change"
    if not np.all(np.isfinite(v)):
        _fail("the path velocity contains NaN or inf")
    return t, x, v, column, source


@click.command(name="simulate", context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--model", default=None, help="vexat or hill (required).")
@click.option("--tendon", default="elastic", show_default=True, help="elastic or rigid.")
@click.option(
    "--preset",
    default="fig12",
    show_default=True,
    help="Cat soleus preset: fig12 (Tables 4/5) or fig3 (XE fit to Kirsch Fig. 3).",
)
@click.option(
    "--params", "params_file", default=None, help="Parameter TOML file (overrides --preset)."
)
@click.option(
    "--waveform", default=None, help="waveforms.csv (vexatlab perturb) with a time_s column."
)
@click.option("--column", default=None, help="Length-change column, e.g. length_1.6mm_90hz_m.")
@click.option(
    "--velocity-column",
    default=None,
    help="Path-velocity column (default: the velocity_… twin, else the spectral derivative).",
)
@click.option("--ramp-change-m", default=None, help="Ramp: length change at the ramp end [m].")
@click.option("--ramp-start-s", default=None, help="Ramp start time [s].")
@click.option("--ramp-end-s", default=None, help="Ramp end time [s].")
@click.option("--activation", default=None, help="Constant excitation in [0, 1].")
@click.option(
    "--force-N",
    "force_N",
    default=None,
    help="Nominal tendon force [N]; the excitation is the Kirsch static-Hill value (default 5).",
)
@click.option(
    "--excitation-on-s", default=None, help="Excitation step on time [s] (default: always on)."
)
@click.option("--excitation-off-s", default=None, help="Excitation step off time [s].")
@click.option(
    "--path-length-m",
    default=None,
    help="Operating-point path length [m] (default: the Kirsch operating point).",
)
@click.option(
    "--t-end", "t_end", default=None, help="End time [s] (default: the waveform's end, else 1 s)."
)
@click.option(
    "--fs-hz", default="333", show_default=True, help="Output rate without a waveform [Hz]."
)
@click.option(
    "--hill-fiber-damping",
    default=None,
    help="Hill fiber damping β (default 0.1 elastic, 0 rigid, as in Kirsch).",
)
@click.option("--method", default="compiled", show_default=True, help="compiled or scipy.")
@click.option("--rtol", default="1e-6", show_default=True, help="Relative tolerance.")
@click.option("--atol", default="1e-6", show_default=True, help="Absolute tolerance.")
@click.option("--max-step-s", default="1e-3", show_default=True, help="Largest step [s].")
@click.option(
    "--out", "out_dir", default=None, help="Output directory (required; created if missing)."
)
def command(**opts) -> None:
    """Simulate one prescribed-length trial; write DIR/trial.csv and DIR/manifest.json."""
    try:
        _run(opts)
    except _InputError as exc:
        click.echo(f"Error: {exc}", err=True)
        sys.exit(2)


def _run(opts: dict) -> None:
    from vexatlab import simulate as sim
    from vexatlab.models import ModelError

    for name, key in (("--model", "model"), ("--out", "out_dir")):
        if opts[key] is None:
            _fail(f"{name} is required")
    model = _choice("--model", opts["model"], ("vexat", "hill"))
    tendon = _choice("--tendon", opts["tendon"], ("elastic", "rigid"))
    method = _choice("--method", opts["method"], ("compiled", "scipy"))
    rtol = _number("--rtol", opts["rtol"], 0.0, 1.0, lo_open=True)
    atol = _number("--atol", opts["atol"], 0.0, lo_open=True)
    max_step = _number("--max-step-s", opts["max_step_s"], 0.0, lo_open=True)
    fs = _number("--fs-hz", opts["fs_hz"], 0.0, lo_open=True)
    if opts["activation"] is not None and opts["force_N"] is not None:
        _fail("--activation and --force-N are mutually exclusive; give one")
    if opts["waveform"] is not None and opts["ramp_change_m"] is not None:
        _fail("--waveform and --ramp-change-m are mutually exclusive; give one")

    if opts["params_file"] is not None:
        from vexatlab.params import MuscleParameters

        if not Path(opts["params_file"]).is_file():
            _fail(f"--params = {opts['params_file']!r} is not a readable file")
        try:
            params = MuscleParameters.from_toml(opts["params_file"])
        except Exception as exc:  # noqa: BLE001 - report the parser's message in one line
            _fail(f"--params = {opts['params_file']!r}: {str(exc).splitlines()[0]}")
        if getattr(params, "tendon", tendon) != tendon:
            params = params.replace(tendon=tendon)
        preset = None
    else:
        from vexatlab.presets import cat_soleus

        preset = _choice("--preset", opts["preset"], ("fig12", "fig3"))
        params = cat_soleus(tendon=tendon, fit=preset, model=model)

    damping = _number("--hill-fiber-damping", opts["hill_fiber_damping"], 0.0)
    if damping is None:
        damping = 0.1 if tendon == "elastic" else 0.0

    try:
        lp0 = _number("--path-length-m", opts["path_length_m"], 0.0, lo_open=True)
        if lp0 is None:
            lp0 = sim.kirsch_operating_point(params)

        velocity_source = None
        column = None
        if opts["waveform"] is not None:
            t, dx, v, column, velocity_source = _load_waveform(
                opts["waveform"], opts["column"], opts["velocity_column"]
            )
            t_end = _number("--t-end", opts["t_end"], t[0], t[-1], lo_open=True)
            if t_end is not None:
                keep = t <= t_end + 1e-12
                t, dx, v = t[keep], dx[keep], v[keep]
        else:
            t_end = _number("--t-end", opts["t_end"], 0.0, lo_open=True)
            t_end = 1.0 if t_end is None else t_end
            n = max(int(round(t_end * fs)) + 1, 2)
            t = np.linspace(0.0, t_end, n)
            if opts["ramp_change_m"] is not None:
                change = _number("--ramp-change-m", opts["ramp_change_m"])
                t0 = _number("--ramp-start-s", opts["ramp_start_s"] or 0.0, 0.0, t_end)
                t1 = _number("--ramp-end-s", opts["ramp_end_s"] or t_end, t0, t_end, lo_open=True)
                dx, v = sim.ramp(t, 0.0, change, t0, t1)
                velocity_source = "ramp slope"
            else:
                dx, v = np.zeros_like(t), np.zeros_like(t)
                velocity_source = "constant path"

        if opts["activation"] is not None:
            a = _number("--activation", opts["activation"], 0.0, 1.0)
            force_target = None
        else:
            force_target = _number("--force-N", opts["force_N"] or 5.0, 0.0, lo_open=True)
            a = sim.kirsch_activation(params, lp0, force_target)
            if not a <= 1.0:
                _fail(
                    f"--force-N = {force_target} needs excitation {a:.4g}; allowed range of the "
                    f"excitation is [0, 1]"
                )
        t_on = _number("--excitation-on-s", opts["excitation_on_s"])
        t_off = _number("--excitation-off-s", opts["excitation_off_s"])
        if t_on is None and t_off is None:
            excitation = float(a)
        else:
            excitation = sim.StepExcitation(
                float(a), -math.inf if t_on is None else t_on, math.inf if t_off is None else t_off
            )

        result = sim.simulate(
            model,
            params,
            t,
            lp0 + dx,
            v,
            excitation,
            hill_fiber_damping=damping,
            rtol=rtol,
            atol=atol,
            max_step_s=max_step,
            method=method,
        )
    except ModelError as exc:
        _fail(str(exc).splitlines()[0])

    out = Path(opts["out_dir"])
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _fail(f"--out = {opts['out_dir']!r} cannot be created ({exc.strerror})")
    df = result.to_dataframe()
    _atomic_write(out / "trial.csv", df.to_csv(index=False, float_format="%.12g"))
    manifest = {
        "command": "vexatlab simulate",
        "options": {k: v for k, v in opts.items()},
        "model": model,
        "tendon": tendon,
        "parameters": getattr(params, "name", None),
        "preset": preset,
        "path_length_operating_point_m": lp0,
        "waveform_column": column,
        "path_velocity_source": velocity_source,
        "excitation": float(a),
        "target_force_N": force_target,
        "hill_fiber_damping": damping if model == "hill" else None,
        "solver": result.solver,
        "n_samples": int(t.size),
        "columns": list(df.columns),
        "versions": _versions(),
    }
    _atomic_write(out / "manifest.json", json.dumps(manifest, indent=2, default=str) + "\n")
    click.echo(
        f"wrote {out / 'trial.csv'} ({t.size} samples, final tendon force "
        f"{result.tendon_force_N[-1]:.6g} N, {result.solver['wall_time_s']:.3g} s)"
    )
