"""`vexatlab simulate`: simulate one prescribed-length trial and write its CSV and summary.

Writes, to ``--out DIR``:

* ``trial.csv``: one row per output time; column names carry units. ``length_change_m`` is the
  path length minus the operating-point path length ℓ^P_0, so the file feeds ``vexatlab sysid``
  directly (``--input length_change_m --output tendon_force_N --velocity-col
  path_velocity_m_per_s``);
* ``manifest.json``: every option, the parameter set that ran (``parameter_values``: a
  ``--params`` file's values with the ``--tendon`` that ran; ``params_file_tendon`` the
  file's own tendon when it is another, which is also noted on stderr), the operating point,
  the excitation, solver settings and statistics, package versions;
* ``trial.json``: the manifest plus a ``summary`` (initial/final/min/max tendon force, activation,
  target vs reached force, wall time);
* ``trial.png`` with ``--plot``: length change, tendon force, stiffness and damping against time.

``--force`` (alias ``--force-N``) picks the excitation by the reference's closed-form static Hill
rule at the Kirsch operating point (spec kirsch1994 §2.2); the force actually reached (the
equilibrium tendon force at t₀) is reported beside the target. Bad input (a waveform with NaN/inf,
non-increasing time or fewer than 2 samples, a path length that puts the fiber at α ≥ 90° or makes
the tendon too slack for the model, activation outside [0, 1], an unknown preset, ...) gets a
one-line ``Error:`` naming the problem, and exit status 2.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import click
import numpy as np

from vexatlab._io import atomic_write_bytes, csv_text, json_text
from vexatlab.commands._runs import model_file_option
from vexatlab.provenance import versions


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
    ok = bool(np.isfinite(v)) and (v > lo if lo_open else v >= lo)
    ok = ok and (v < hi if hi_open else v <= hi)
    if not ok:
        _fail(f"{name} = {value} is outside the allowed range {_range(lo, hi, lo_open, hi_open)}")
    return v


def _range(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    return f"{left}{lo:g}, {hi:g}{right}"


#: Largest number of output samples of one simulated trial (``--t-end`` × ``--fs-hz``): each
#: output column is 8 bytes a sample, and ~20 columns are written.
MAX_SAMPLES = 5_000_000


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        _fail(f"{name} = {value!r} is not allowed; allowed values: {', '.join(allowed)}")
    return value


def _atomic_write(path: Path, data: str | bytes) -> None:
    """Write ``data`` (text or bytes) to ``path`` atomically."""
    atomic_write_bytes(path, data if isinstance(data, bytes) else data.encode("utf-8"))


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
    t = pd.to_numeric(df["time_s"], errors="coerce").to_numpy(dtype=float)
    x = pd.to_numeric(df[column], errors="coerce").to_numpy(dtype=float)
    if t.size < 2:
        _fail(f"--waveform = {path!r} has {t.size} sample(s); at least 2 are needed")
    if not np.all(np.isfinite(t)):
        _fail(f"--waveform: the 'time_s' column of {path!r} contains NaN, inf or non-numbers")
    if not np.all(np.diff(t) > 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        _fail(
            f"--waveform: the 'time_s' column of {path!r} must be strictly increasing; row {k} "
            f"has t = {t[k]:g} s after t = {t[k - 1]:g} s"
        )
    if not np.all(np.isfinite(x)):
        _fail(f"--column = {column!r} contains NaN, inf or non-numbers")
    if velocity_column is None:
        twin = None
        if column.startswith("length_") and column.endswith("_m"):
            twin = "velocity_" + column[len("length_") :] + "_per_s"
        if twin is not None and twin in df.columns:
            velocity_column = twin
    if velocity_column is not None:
        if velocity_column not in df.columns:
            _fail(f"--velocity-column = {velocity_column!r} is not in {path!r}")
        v = pd.to_numeric(df[velocity_column], errors="coerce").to_numpy(dtype=float)
        source = f"column {velocity_column}"
    else:
        from perturbations import PerturbationInputError, spectral_derivative

        fs = (t.size - 1) / (t[-1] - t[0])
        try:
            v = spectral_derivative(x, fs)
        except PerturbationInputError as exc:
            _fail(f"--waveform: no path velocity ({str(exc).splitlines()[0]})")
        source = "spectral derivative of the length change"
    if not np.all(np.isfinite(v)):
        _fail("the path velocity contains NaN, inf or non-numbers")
    return t, x, v, column, source


@click.command(name="simulate", context_settings={"help_option_names": ["-h", "--help"]})
@model_file_option
@click.option(
    "--model",
    default=None,
    help="A registered model (`vexatlab models list`); default: the --params file's model.",
)
@click.option(
    "--tendon",
    default=None,
    help="elastic or rigid [default: the --params file's tendon, else the model's first].",
)
@click.option(
    "--preset",
    default=None,
    help="Named parameter set. VEXAT/Hill: the cat soleus fit, fig12 (Tables 4/5; default) or "
    "fig3 (XE fit to Kirsch Fig. 3); another model: one of its presets (`vexatlab models show "
    "NAME`) [default: the model's default set].",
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
    "--force",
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
@click.option(
    "--plot", is_flag=True, help="Also write DIR/trial.png (length, force, stiffness, damping)."
)
def command(**opts) -> None:
    """Simulate one prescribed-length trial; write DIR/trial.csv, manifest.json and trial.json
    (and trial.png with --plot)."""
    try:
        _run(opts)
    except _InputError as exc:
        click.echo(f"Error: {exc}", err=True)
        sys.exit(2)


def _run(opts: dict) -> None:
    from vexatlab import simulate as sim
    from vexatlab.models import ModelError

    wall0 = time.perf_counter()
    for name, key in (("--out", "out_dir"),):
        if opts[key] is None:
            _fail(f"{name} is required")
    from vexatlab.models import registry
    from vexatlab.params import MuscleParameters

    params = None
    if opts["params_file"] is not None:
        if not Path(opts["params_file"]).is_file():
            _fail(f"--params = {opts['params_file']!r} is not a readable file")
        try:
            params = registry.load_parameters(opts["params_file"])
        except Exception as exc:  # noqa: BLE001 - report the parser's message in one line
            _fail(f"--params = {opts['params_file']!r}: {_first_line(exc)}")
    file_model = registry.model_of(params) if params is not None else None
    if opts["model"] is None and file_model is None:
        _fail("--model is required (or give a --params file that names its model)")
    model = _choice("--model", opts["model"] or file_model, registry.names())
    spec = registry.get(model)
    if params is not None and not isinstance(params, spec.parameter_type):
        _fail(
            f"--params = {opts['params_file']!r} is a {type(params).__name__} set; model "
            f"{model!r} takes {spec.parameter_type.__name__}"
        )
    default_tendon = getattr(params, "tendon", None) or spec.tendons[0]
    tendon = _choice("--tendon", opts["tendon"] or default_tendon, spec.tendons)
    method = _choice("--method", opts["method"], ("compiled", "scipy"))
    rtol = _number("--rtol", opts["rtol"], 0.0, 1.0, lo_open=True)
    atol = _number("--atol", opts["atol"], 0.0, lo_open=True)
    max_step = _number("--max-step-s", opts["max_step_s"], 0.0, lo_open=True)
    fs = _number("--fs-hz", opts["fs_hz"], 0.0, lo_open=True)
    if opts["activation"] is not None and opts["force_N"] is not None:
        _fail("--activation and --force are mutually exclusive; give one")
    if opts["waveform"] is not None and opts["ramp_change_m"] is not None:
        _fail("--waveform and --ramp-change-m are mutually exclusive; give one")

    file_tendon = None
    if params is not None:
        params, file_tendon = sim.for_tendon(params, tendon)
        if file_tendon is not None:
            click.echo(
                f"note: --tendon {tendon}: {opts['params_file']} is a {file_tendon}-tendon set "
                f"(tendon = {file_tendon!r}); this trial runs the {tendon} tendon with the "
                "file's other values, and manifest.json's parameter_values say so",
                err=True,
            )
        preset = None
    elif issubclass(spec.parameter_type, MuscleParameters):
        from vexatlab.presets import cat_soleus

        preset = _choice("--preset", opts["preset"] or "fig12", ("fig12", "fig3"))
        params = cat_soleus(tendon=tendon, fit=preset, model=model)
    elif opts["preset"] is not None:
        preset = _choice("--preset", opts["preset"], tuple(spec.presets))
        params = spec.presets[preset]()
    else:
        preset = "default"
        params = spec.default_parameters(tendon)
    muscle = isinstance(params, MuscleParameters)

    if opts["hill_fiber_damping"] is not None and "fiber_damping" not in spec.options:
        _fail(f"--hill-fiber-damping does not apply to model {model!r} (it has no fiber damping)")
    damping = _number("--hill-fiber-damping", opts["hill_fiber_damping"], 0.0)
    own = getattr(params, "opensim", None)
    if own is not None:
        # an OpenSim muscle carries its own fibre damping; another value is not silently used
        if damping is not None and damping != own.effective_fiber_damping:
            _fail(
                f"--hill-fiber-damping = {damping!r} differs from the parameter file's "
                f"[opensim] fiber_damping = {own.fiber_damping!r} (effective "
                f"{own.effective_fiber_damping!r}); edit the file to change it"
            )
        damping = own.effective_fiber_damping
    if damping is None:
        damping = 0.1 if tendon == "elastic" else 0.0

    try:
        from vexatlab.protocols import operating_point

        force_target = None
        if opts["activation"] is None:
            force_target = _number("--force", opts["force_N"] or 5.0, 0.0, lo_open=True)
        lp0 = _number("--path-length-m", opts["path_length_m"], 0.0, lo_open=True)
        held = None if muscle else operating_point(model, params, tendon, force_target or 5.0)
        if lp0 is None:
            # a muscle's Kirsch path length does not depend on the force
            lp0 = sim.kirsch_operating_point(params) if muscle else held.path_length_m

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
                if t.size < 2:
                    _fail(
                        f"--t-end = {t_end:g} s leaves {t.size} waveform sample(s); at least 2 "
                        "are needed"
                    )
        else:
            t_end = _number("--t-end", opts["t_end"], 0.0, lo_open=True)
            t_end = 1.0 if t_end is None else t_end
            if t_end * fs > MAX_SAMPLES:
                _fail(
                    f"--t-end × --fs-hz = {t_end:g} s × {fs:g} Hz = {t_end * fs:.3g} samples; "
                    f"allowed at most {MAX_SAMPLES:,} (shorten the trial or lower the rate)"
                )
            n = max(int(round(t_end * fs)) + 1, 2)
            t = np.linspace(0.0, t_end, n)
            if opts["ramp_change_m"] is not None:
                change = _number("--ramp-change-m", opts["ramp_change_m"])
                t0 = _number("--ramp-start-s", opts["ramp_start_s"] or 0.0, 0.0, t_end)
                t1 = _number("--ramp-end-s", opts["ramp_end_s"] or t_end, t0, t_end, lo_open=True)
                dx, v = sim.ramp(t, t0, t1, 0.0, change)
                velocity_source = "ramp slope"
            else:
                dx, v = np.zeros_like(t), np.zeros_like(t)
                velocity_source = "constant path"
        path = lp0 + dx
        if muscle:
            _check_path(params, tendon, t, path)

        if opts["activation"] is not None:
            a = _number("--activation", opts["activation"], 0.0, 1.0)
        else:
            a = (
                sim.kirsch_activation(params, lp0, force_target) if muscle
                else held.excitation
            )  # fmt: skip
            if not a <= 1.0:
                _fail(
                    f"--force = {force_target} N needs excitation {a:.4g}; allowed range of the "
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

        try:
            result = sim.simulate(
                model,
                params,
                t,
                path,
                v,
                excitation,
                hill_fiber_damping=damping,
                rtol=rtol,
                atol=atol,
                max_step_s=max_step,
                method=method,
                tendon=tendon,
            )
        except ModelError as exc:
            _fail(_explain_model_error(exc, params, tendon, t, path) if muscle else str(exc))
    except ModelError as exc:
        _fail(_first_line(exc))

    out = Path(opts["out_dir"])
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _fail(f"--out = {opts['out_dir']!r} cannot be created ({exc.strerror})")
    df = result.to_dataframe()
    # the length change ℓ^P − ℓ^P_0: the sysid input without a DC offset
    df.insert(df.columns.get_loc("path_length_m") + 1, "length_change_m", df["path_length_m"] - lp0)
    _atomic_write(out / "trial.csv", csv_text(df, "%.12g"))
    f = result.tendon_force_N
    reached = float(f[0])
    manifest = {
        "command": "vexatlab simulate",
        "options": {k: v for k, v in opts.items()},
        "model": model,
        "tendon": tendon,
        "parameters": getattr(params, "name", None),
        "preset": preset,
        # the set that ran (a --params file's with the --tendon that ran, which the file's
        # own tendon, when another, is kept beside)
        "parameter_values": params.to_dict() if hasattr(params, "to_dict") else None,
        "params_file_tendon": file_tendon,
        "path_length_operating_point_m": lp0,
        "waveform_column": column,
        "path_velocity_source": velocity_source,
        "excitation": float(a),
        "target_force_N": force_target,
        "hill_fiber_damping": damping if "fiber_damping" in spec.options else None,
        "solver": result.solver,
        "n_samples": int(t.size),
        "columns": list(df.columns),
        "versions": versions(),
    }
    _atomic_write(out / "manifest.json", json_text(manifest))
    files = ["trial.csv", "manifest.json", "trial.json"]
    if opts["plot"]:
        _atomic_write(out / "trial.png", _plot(result, lp0, model, tendon, params))
        files.append("trial.png")
    act = result.activation
    summary = {
        "initial_tendon_force_N": reached,
        "final_tendon_force_N": float(f[-1]),
        "min_tendon_force_N": float(np.min(f)),
        "max_tendon_force_N": float(np.max(f)),
        "excitation": float(a),
        "initial_activation": float(act[0]),
        "final_activation": float(act[-1]),
        "min_activation": float(np.min(act)),
        "max_activation": float(np.max(act)),
        "target_force_N": force_target,
        "reached_force_N": reached,
        "force_error_N": None if force_target is None else reached - force_target,
        "duration_s": float(t[-1] - t[0]),
        "n_samples": int(t.size),
        "simulation_wall_time_s": float(result.solver["wall_time_s"]),
        "wall_time_s": time.perf_counter() - wall0,
        "files": files,
    }
    _atomic_write(out / "trial.json", json_text({**manifest, "summary": summary}))
    force_note = (
        f"target force {force_target:g} N, reached {reached:.6g} N at excitation {a:.6g}"
        if force_target is not None
        else f"excitation {a:.6g}, initial tendon force {reached:.6g} N"
    )
    click.echo(
        f"wrote {out / 'trial.csv'} ({t.size} samples; {force_note}; final tendon force "
        f"{f[-1]:.6g} N; {result.solver['wall_time_s']:.3g} s)"
    )


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else exc.__class__.__name__


def _check_path(params, tendon: str, t: np.ndarray, path: np.ndarray) -> None:
    """Reject path lengths outside the models' domain before simulating.

    A rigid tendon fixes the fiber along the tendon at ℓ^P − ℓsT; at or below 0 the fiber would
    stand at α ≥ 90° (the reference silently loses the sign there, spec model.md §1.5).
    """
    if not np.all(np.isfinite(path) & (path > 0.0)):
        k = int(np.argmax(~(np.isfinite(path) & (path > 0.0))))
        _fail(f"path length {path[k]:.6g} m at t = {t[k]:.6g} s; allowed range (0, inf) m")
    if tendon == "rigid":
        lts = float(params.architecture.tendon_slack_length_m)
        lat = path - lts
        if not np.all(lat > 0.0):
            k = int(np.argmin(lat))
            _fail(
                f"path length {path[k]:.6g} m at t = {t[k]:.6g} s puts the rigid-tendon fiber at "
                f"α ≥ 90° (path − tendon slack length = {lat[k]:.3g} m ≤ 0); the path must exceed "
                f"the tendon slack length {lts:.6g} m"
            )


def _explain_model_error(exc, params, tendon: str, t: np.ndarray, path: np.ndarray) -> str:
    """One line naming the problem when the model cannot follow the path."""
    msg = _first_line(exc)
    if tendon != "elastic" or not ("equilibrium" in msg or "integration failed" in msg):
        return msg
    arch = params.architecture
    lo, lts = float(arch.optimal_fiber_length_m), float(arch.tendon_slack_length_m)
    lat_o = lo * math.cos(float(arch.pennation_angle_rad))
    k = int(np.argmin(path))
    if path[k] < lat_o + lts:
        return (
            f"path length {path[k]:.6g} m at t = {t[k]:.6g} s makes the elastic tendon shorter "
            f"than its slack length {lts:.6g} m by more than the model tolerates ({msg})"
        )
    return msg


def _plot(result, lp0: float, model: str, tendon: str, params) -> bytes:
    """PNG (150 dpi) of length change, tendon force, stiffness and damping against time."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    o = result.outputs
    t = result.time_s
    fig, axes = plt.subplots(4, 1, figsize=(7.0, 8.0), sharex=True)
    ax = axes[0]
    ax.plot(t, (result.path_length_m - lp0) * 1e3, lw=1.0, label=r"path $\ell^P - \ell^P_0$")
    lat = o.get("fiber_length_along_tendon_m")
    if lat is not None:
        ax.plot(
            t,
            (lat - lat[0]) * 1e3,
            lw=1.0,
            label=r"fiber along the tendon, $\ell^M_{AT} - \ell^M_{AT}(t_0)$",
        )
    ax.set_ylabel("length change (mm)")
    ax.legend(frameon=False, fontsize=7)
    axes[1].plot(t, result.tendon_force_N, lw=1.0)
    axes[1].set_ylabel("tendon force (N)")
    axes[2].plot(t, o["musculotendon_stiffness_N_per_m"] / 1e3, lw=1.0)
    axes[2].set_ylabel("stiffness (N/mm)")
    axes[3].plot(t, o["musculotendon_damping_Ns_per_m"] / 1e3, lw=1.0)
    axes[3].set_ylabel("damping (N·s/mm)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, lw=0.3, alpha=0.5)
    fig.suptitle(
        f"{model} {tendon} tendon: {getattr(params, 'name', '')}, "
        f"excitation {float(result.excitation[0]):.4g}",
        fontsize=9,
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150)
    plt.close(fig)
    return buf.getvalue()
