"""`vexatlab sysid`: frequency response, spring-damper fit and VAF of any x/y recording."""

from __future__ import annotations

import io
import math
import platform
import sys
from pathlib import Path
from typing import NoReturn

import click

INPUT_SCALE_TO_M = {"m": 1.0, "mm": 1e-3}
OUTPUT_SCALE_TO_N = {"N": 1.0, "mN": 1e-3}

#: largest relative difference allowed between --fs and the rate of the time column
FS_RTOL = 1e-6

#: default largest rms of the input perturbation (mean removed), in m: 20 mm rms is beyond
#: any muscle or joint length perturbation (the Kirsch protocol's largest is 1.6 mm; tendon and
#: whole-muscle experiments use up to ~10 mm), while a millimetre recording read as metres has
#: an rms of its millimetre value (a 0.05 mm perturbation reads 0.05 "m")
MAX_INPUT_RMS_M = 0.02
#: below this rms (m) the input is warned about as likely already in m when --input-unit mm:
#: 0.1 um is below any length perturbation of a muscle or a joint
MIN_INPUT_RMS_M = 1e-7


def _fail(ctx: click.Context, message: str) -> NoReturn:
    click.echo(f"Error: {message}", err=True)
    ctx.exit(2)
    raise AssertionError  # pragma: no cover


def _check_input_magnitude(ctx, x_m, input_unit, option_value, column) -> str | None:
    """Refuse an input whose perturbation cannot be a length in the given unit; return a
    warning for one that is implausibly small."""
    import numpy as np

    rms = float(np.std(x_m))
    if rms > option_value:
        hint = "; the column is likely in mm: give --input-unit mm" if input_unit == "m" else ""
        _fail(
            ctx,
            f"--input: column {column!r} has an rms perturbation of {rms:.4g} m (mean removed, "
            f"read as {input_unit}), more than any muscle or joint length perturbation "
            f"(--max-input-rms-m {option_value:g} m){hint}; or raise --max-input-rms-m",
        )
    if input_unit == "mm" and rms < MIN_INPUT_RMS_M:
        return (
            f"--input: column {column!r} has an rms perturbation of {rms:.3g} m with "
            f"--input-unit mm, below {MIN_INPUT_RMS_M:g} m: is the column already in metres "
            "(then drop --input-unit mm, K and B are 1000 times too large)?"
        )
    return None


def _columns(f):
    """--input and --output, shared by sysid and sysid-ensemble."""
    f = click.option("--output", "output_col", required=True,
                     help="Column of the output y(t) (force).")(f)  # fmt: skip
    return click.option("--input", "input_col", required=True,
                        help="Column of the input x(t) (length).")(f)  # fmt: skip


def _rate_and_units(f):
    """--fs, --input-unit and --output-unit, shared by sysid and sysid-ensemble."""
    f = click.option("--output-unit", type=click.Choice(sorted(OUTPUT_SCALE_TO_N)), default="N",
                     show_default=True, help="Unit of the output column.")(f)  # fmt: skip
    f = click.option("--input-unit", type=click.Choice(sorted(INPUT_SCALE_TO_M)), default="m",
                     show_default=True, help="Unit of the input column.")(f)  # fmt: skip
    return click.option(
        "--fs", "fs_hz", type=float, default=None,
        help="Sample rate in Hz (for a file without a time column; with one, it must agree).",
    )(f)  # fmt: skip


@click.command(name="sysid")
@click.argument("recording", type=click.Path(dir_okay=False))
@_columns
@click.option(
    "--time-col",
    default=None,
    help="Column of sample times in s (default: time_s). With --fs too, the two rates must "
    "agree to 1e-6 relative.",
)
@_rate_and_units
@click.option(
    "--velocity-col",
    default=None,
    help="Column of dx/dt in input-unit/s for the VAF (default: spectral derivative).",
)
@click.option(
    "--derivative",
    type=click.Choice(["correct", "reference"]),
    default="correct",
    show_default=True,
    help="Spectral derivative variant used when no velocity column.",
)
@click.option(
    "--band-rule",
    type=click.Choice(["reference", "paper"]),
    default="reference",
    show_default=True,
    help="Analysis-band rule.",
)
@click.option("--lo-hz", type=float, default=4.0, show_default=True, help="Lower band limit (Hz).")
@click.option(
    "--hi-hz",
    type=float,
    default=None,
    help="Upper band limit in Hz, e.g. the perturbation bandwidth (default: the input's "
    "power bandwidth, the lowest frequency below which 90 % of the input power at f >= "
    "--lo-hz lies; the band used is printed and written to fit.json).",
)
@click.option(
    "--threshold", type=float, default=0.67, show_default=True, help="Coherence-squared threshold."
)
@click.option(
    "--fit",
    "model",
    type=click.Choice(["spring-damper", "spring-damper-mass"]),
    default="spring-damper",
    show_default=True,
    help="Parametric model.",
)
@click.option(
    "--objective",
    type=click.Choice(["least-squares", "reference"]),
    default="least-squares",
    show_default=True,
    help="Fit objective: least squares on the complex response, or the reference's quartic "
    "normalised by the top band bin (Kirsch parity; on a mass-dominated system it gave K "
    "3.3 times the truth).",
)
@click.option(
    "--detrend",
    type=click.Choice(["mean", "linear", "none"]),
    default="mean",
    show_default=True,
    help="Removed from x, y (and a velocity column) over the record and from each Welch "
    "segment: mean (an absolute length's offset), linear (also a drift), none (the "
    "reference's; an offset then biases K and B). Written to fit.json (diagnostics.detrend).",
)
@click.option(
    "--fit-bins",
    type=click.Choice(["coherent", "band"]),
    default="coherent",
    show_default=True,
    help="Fit only the band bins whose coherence^2 reaches --threshold (coherent), or every "
    "band bin (band, the reference's).",
)
@click.option(
    "--delay",
    type=click.Choice(["estimate", "none"]),
    default="estimate",
    show_default=True,
    help="estimate: also fit (K + B s (+ M s^2)) exp(-s tau) and keep it when the F-test of "
    "the delay has p < 1e-6 (a sensor or filter delay otherwise lowers B); the delay is "
    "printed and written to fit.json. none: no delay in the fit (a significant one is still "
    "warned about: its phase residual is linear in frequency). Welch method only.",
)
@click.option(
    "--max-input-rms-m",
    type=float,
    default=MAX_INPUT_RMS_M,
    show_default=True,
    help="Largest rms of the input perturbation in m (mean removed) taken as a length; "
    "more is refused (exit 2) as a likely unit error: a recording in mm read as m has a "
    "1000 times too small K (give --input-unit mm). With --input-unit mm an rms below "
    "1e-7 m is warned about (likely already in m).",
)
@click.option(
    "--offset-index",
    type=int,
    default=99,
    show_default=True,
    help="0-based sample subtracted from y (99 = MATLAB sample 100); -1: none.",
)
@click.option(
    "--nperseg",
    type=int,
    default=None,
    help="Welch segment length (default MATLAB's fix(N/4.5), capped at 4096 samples so that "
    "frf.csv stays at most 2049 rows however long the record).",
)
@click.option("--noverlap", type=int, default=None, help="Welch overlap (default nperseg // 2).")
@click.option("--nfft", type=int, default=None, help="FFT length (MATLAB default).")
@click.option(
    "--method",
    type=click.Choice(["welch", "irf"]),
    default="welch",
    show_default=True,
    help="welch: H1 frequency response + fit (frf.csv, bode.png); irf: two-sided impulse "
    "response with pseudo-inverse (MDL) order selection and its K/B fit (irf.csv, irf.png).",
)
@click.option(
    "--irf-lags",
    type=int,
    default=None,
    help="IRF lags each side in samples (default 50 ms); only with --method irf. At most a "
    "quarter of the record, and as many as the IRF's matrices fit in half the machine's "
    "available memory (32 bytes x lags^2 + 24 bytes x lags x bins); more is refused with "
    "the maximum.",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Output directory (created if missing).",
)
@click.pass_context
def command(
    ctx: click.Context,
    recording: str,
    input_col: str,
    output_col: str,
    time_col: str | None,
    fs_hz: float | None,
    input_unit: str,
    output_unit: str,
    velocity_col: str | None,
    derivative: str,
    band_rule: str,
    lo_hz: float,
    hi_hz: float | None,
    threshold: float,
    model: str,
    objective: str,
    detrend: str,
    fit_bins: str,
    delay: str,
    max_input_rms_m: float,
    offset_index: int,
    nperseg: int | None,
    noverlap: int | None,
    nfft: int | None,
    method: str,
    irf_lags: int | None,
    out_dir: str,
) -> None:
    """Frequency response (H1, coherence, confidence bounds), spring-damper fit and VAF of
    RECORDING.csv: writes frf.csv, fit.json and bode.png to --out (--method irf: irf.csv,
    fit.json and irf.png).

    Defaults are for a real recording (sysid.analyse_recording): the mean is removed, the
    fit is least squares on the coherent band bins, and a delay is estimated. Warned about
    (stderr and fit.json "warnings"): clipping (at least 0.1 % of a column's samples within
    1e-6 of its range from its maximum or minimum, in 2 or more runs); a non-stationary input
    (median over band bins of mean(S^2) / mean(S)^2 across Welch segments above 2.6: about
    1.75 for stationary noise, 3.5-10 for a sweep), whose jackknife intervals are withheld; a
    delay kept in the fit; negative damping; a parameter whose 95 % interval is wider than
    +-10 % of its value. Refused (exit 2): an input rms above --max-input-rms-m (20 mm: a
    millimetre column read as metres). The Kirsch reference's analysis is --detrend none
    --objective reference --fit-bins band --delay none."""
    import numpy as np
    import pandas as pd

    import perturbations
    import sysid
    from sysid._validate import as_signal
    from vexatlab._io import atomic_write_bytes as _atomic_write_bytes
    from vexatlab._io import atomic_write_text as _atomic_write_text
    from vexatlab._io import json_text

    path = Path(recording)
    if not path.is_file():
        _fail(ctx, f"RECORDING: file {recording!r} does not exist")
    try:
        df = pd.read_csv(path)
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        _fail(
            ctx, f"RECORDING: {recording!r} is not a readable CSV file ({str(exc).splitlines()[0]})"
        )
    except OSError as exc:
        _fail(ctx, f"RECORDING: cannot read {recording!r} ({exc.strerror})")
    columns = [str(c) for c in df.columns]

    def column(name: str, option: str) -> np.ndarray:
        if name not in df.columns:
            shown = ", ".join(columns[:12]) + (", ..." if len(columns) > 12 else "")
            _fail(ctx, f"{option}: unknown column {name!r}; available columns: {shown}")
        values = pd.to_numeric(df[name], errors="coerce").to_numpy(dtype=float)
        try:
            return as_signal(f"column {name!r}", values)
        except sysid.SysIdInputError as exc:
            _fail(ctx, str(exc))

    try:
        if fs_hz is None:
            tcol = time_col or "time_s"
            if tcol not in df.columns and time_col is None:
                _fail(ctx, "no time column 'time_s' in RECORDING; give --time-col COL or --fs HZ")
            fs = sysid.fs_from_time(column(tcol, "--time-col"))
            fs_source = f"time column {tcol!r}"
        else:
            if not (math.isfinite(fs_hz) and fs_hz > 0):
                _fail(ctx, f"--fs: got {fs_hz!r}, must be a finite number > 0 Hz")
            fs, fs_source = float(fs_hz), "--fs"
            tcol = time_col or ("time_s" if "time_s" in df.columns else None)
            if tcol is not None:  # both given: they must agree
                fs_t = sysid.fs_from_time(column(tcol, "--time-col"))
                if abs(fs - fs_t) > FS_RTOL * fs_t:
                    _fail(
                        ctx,
                        f"--fs {fs:.10g} Hz disagrees with time column {tcol!r} "
                        f"({fs_t:.10g} Hz; relative difference {abs(fs - fs_t) / fs_t:.2g}, "
                        f"allowed {FS_RTOL:g}); drop --fs or give a file without a time column",
                    )
                fs_source = f"--fs (agrees with time column {tcol!r}, {fs_t!r} Hz)"
        x = column(input_col, "--input") * INPUT_SCALE_TO_M[input_unit]
        y = column(output_col, "--output") * OUTPUT_SCALE_TO_N[output_unit]
        if not (math.isfinite(max_input_rms_m) and max_input_rms_m > 0):
            _fail(ctx, f"--max-input-rms-m: got {max_input_rms_m!r}, must be a number > 0 m")
        unit_warning = _check_input_magnitude(ctx, x, input_unit, max_input_rms_m, input_col)
        if velocity_col is not None:
            xdot = column(velocity_col, "--velocity-col") * INPUT_SCALE_TO_M[input_unit]
        else:
            xdot = perturbations.spectral_derivative(x - x.mean(), fs, variant=derivative)
        welch = {
            k: v
            for k, v in (("nperseg", nperseg), ("noverlap", noverlap), ("nfft", nfft))
            if v is not None
        }
        if irf_lags is not None and method != "irf":
            _fail(ctx, "--irf-lags: only with --method irf")
        if method == "irf":
            from sysid.diagnostics import detrend_record

            irf = sysid.impulse_response(
                detrend_record(x, detrend, fs)[0], detrend_record(y, detrend, fs)[0], fs,
                lags=irf_lags, lo_hz=lo_hz, model=model,
                band_hz=None if hi_hz is None else (lo_hz, hi_hz),
                objective=objective,
            )  # fmt: skip
        result = sysid.analyse_recording(
            x, y, fs, hi_hz, xdot=xdot, lo_hz=lo_hz, band_rule=band_rule, threshold=threshold,
            objective=objective, model=model, detrend=detrend, fit_bins=fit_bins,
            delay=("estimate" if delay == "estimate" else "test") if method == "welch" else "none",
            reference_index=None if offset_index < 0 else offset_index, intervals=True,
            x_name=f"column {input_col!r}", y_name=f"column {output_col!r}", **welch,
        )  # fmt: skip
    except (sysid.SysIdInputError, perturbations.PerturbationInputError) as exc:
        _fail(ctx, str(exc))

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _fail(ctx, f"--out: cannot create directory {out_dir!r} ({exc.strerror})")

    warnings = ([unit_warning] if unit_warning else []) + list(result.warnings)
    if method == "irf":
        clip = [c["warning"] for c in result.diagnostics.get("clipping", [])]
        _write_irf(ctx, irf, out, path, input_col, output_col, fs, fs_source, input_unit,
                   output_unit, hi_hz, result.band.input_bandwidth_hz,
                   ([unit_warning] if unit_warning else []) + clip)  # fmt: skip
        return

    table = result.to_dataframe()
    first = [
        "freq_hz",
        "gain_N_per_m",
        "phase_deg",
        "coherence_sq",
        "gain_lo_N_per_m",
        "gain_hi_N_per_m",
        "in_band",
    ]
    table = table[first + [c for c in table.columns if c not in first]]
    _atomic_write_text(out / "frf.csv", table.to_csv(index=False, float_format="%.10g"))

    summary = result.to_dict()
    summary["settings"].update(
        recording=str(path),
        input=input_col,
        output=output_col,
        input_unit=input_unit,
        output_unit=output_unit,
        fs_hz=fs,
        fs_source=fs_source,
        velocity=f"column {velocity_col!r}" if velocity_col else f"spectral ({derivative})",
        derivative=None if velocity_col else derivative,
        max_input_rms_m=max_input_rms_m,
        python=platform.python_version(),
        argv=sys.argv[1:],
    )
    summary["warnings"] = warnings
    _atomic_write_text(out / "fit.json", json_text(summary))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = result.plot()
    fig.suptitle(f"{path.name}: {output_col} / {input_col}", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150)
    plt.close(fig)
    _atomic_write_bytes(out / "bode.png", buf.getvalue())

    band = result.band
    if hi_hz is None:
        limit = (
            f"upper limit {band.hi_limit_hz:.4g} Hz = the input's power bandwidth (90 % of the "
            f"input power at f >= {lo_hz:g} Hz lies below it; --hi-hz not given)"
        )
    else:
        limit = f"upper limit --hi-hz {hi_hz:g} Hz"
    if band.warning:
        click.echo(
            f"Warning: {band.warning}; --hi-hz {band.input_bandwidth_hz:.4g} or no --hi-hz "
            "keeps the band where the input has power",
            err=True,
        )
    for w in warnings:
        click.echo(f"Warning: {w}", err=True)
    if result.ok:
        d = result.diagnostics.get("delay", {})
        if result.fit.delay_s is not None:
            tau = f", delay {result.fit.delay_s * 1e3:.4g} ms (in the fit)"
        elif d.get("estimated"):
            tau = f", delay {d['delay_s'] * 1e3:.3g} ms (not significant, not in the fit)"
        else:
            tau = ""
        mass = "" if result.fit.mass_kg is None else f", M = {result.fit.mass_kg:.6g} kg"
        click.echo(
            f"K = {result.stiffness_N_per_m:.6g} N/m, B = {result.damping_Ns_per_m:.6g} N s/m"
            f"{mass}{tau}, VAF = {result.vaf_time:.4f}, band {band.lo_hz:.3f}-{band.hi_hz:.3f} "
            f"Hz ({limit}); wrote {out}"
        )
    else:
        click.echo(f"Warning: no fit ({result.reason}; {limit}); wrote {out}", err=True)


def _write_irf(ctx, irf, out, path, input_col, output_col, fs, fs_source, input_unit,
               output_unit, hi_hz, input_bandwidth_hz, warnings) -> None:  # fmt: skip
    """irf.csv, fit.json and irf.png of `sysid --method irf`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import sysid.irf
    from vexatlab._io import atomic_write_bytes, atomic_write_text, json_text

    atomic_write_text(out / "irf.csv", irf.to_dataframe().to_csv(index=False, float_format="%.10g"))
    fit = irf.fit
    summary = {
        "ok": fit is not None,
        "reason": "" if fit is not None else "too few bins in the band for the fit",
        "method": "irf",
        "stiffness_N_per_m": fit.stiffness_N_per_m if fit else None,
        "damping_Ns_per_m": fit.damping_Ns_per_m if fit else None,
    }
    if fit is not None and fit.mass_kg is not None:
        summary["mass_kg"] = fit.mass_kg
    summary.update(
        vaf=irf.vaf,
        band_hz=list(irf.band_hz),
        band_upper_limit_source="given" if hi_hz is not None else "input-power",
        input_bandwidth_hz=input_bandwidth_hz,
        irf_order=irf.order,
        irf_n_lags=int(irf.irf.size),
        irf_bounds=sysid.irf.BOUNDS_NOTE,
        warnings=list(warnings),
        settings=dict(
            irf.settings,
            recording=str(path),
            input=input_col,
            output=output_col,
            input_unit=input_unit,
            output_unit=output_unit,
            fs_hz=fs,
            fs_source=fs_source,
            irf_unit="N/(m s) (output / input / s, SI)",
            python=platform.python_version(),
            argv=sys.argv[1:],
        ),
    )
    atomic_write_text(out / "fit.json", json_text(summary))
    fig = irf.plot()
    fig.axes[0].set_title(f"{path.name}: {output_col} / {input_col}", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150)
    plt.close(fig)
    atomic_write_bytes(out / "irf.png", buf.getvalue())
    for w in warnings:
        click.echo(f"Warning: {w}", err=True)
    if fit is not None:
        click.echo(
            f"IRF: K = {fit.stiffness_N_per_m:.6g} N/m, B = {fit.damping_Ns_per_m:.6g} N s/m, "
            f"VAF = {irf.vaf:.4f}, order {irf.order} of {irf.irf.size} lags, fit band "
            f"{irf.band_hz[0]:.3f}-{irf.band_hz[1]:.3f} Hz; wrote {out}"
        )
    else:
        click.echo(f"Warning: IRF written, no fit ({summary['reason']}); wrote {out}", err=True)


@click.command(name="sysid-ensemble")
@click.argument("recordings", type=click.Path(dir_okay=False))
@_columns
@click.option(
    "--realisation-col",
    required=True,
    help="Column naming the realisation of each row (rows of one realisation in time order).",
)
@click.option(
    "--time-col",
    default=None,
    help="Column of sample times in s (default: time_s); every realisation must share it.",
)
@_rate_and_units
@click.option(
    "--velocity-col",
    default=None,
    help="Column of dx/dt in input-unit/s (default: the spectral derivative of each "
    "realisation, exact below Nyquist away from the record's first and last ~10 samples; "
    "central differences biased B by +6.7 % for a 40 Hz perturbation at 1 kHz).",
)
@click.option(
    "--max-input-rms-m",
    type=float,
    default=MAX_INPUT_RMS_M,
    show_default=True,
    help="Largest rms of the input perturbation in m (deviation from the ensemble mean) "
    "taken as a length; more is refused (exit 2) as a likely unit error (give "
    "--input-unit mm).",
)
@click.option(
    "--window-s",
    type=float,
    default=0.0,
    show_default=True,
    help="Pool the samples within +-WINDOW_S of each time (0: each time on its own).",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Output directory (created if missing).",
)
@click.pass_context
def ensemble_command(
    ctx: click.Context,
    recordings: str,
    input_col: str,
    output_col: str,
    realisation_col: str,
    time_col: str | None,
    fs_hz: float | None,
    input_unit: str,
    output_unit: str,
    velocity_col: str | None,
    max_input_rms_m: float,
    window_s: float,
    out_dir: str,
) -> None:
    """Time-varying stiffness K(t), damping B(t) and VAF(t) by ensemble identification of
    RECORDINGS.csv (long format: one row per sample, a column naming the realisation): writes
    time_varying.csv, time_varying.png and ensemble.json to --out."""
    import numpy as np
    import pandas as pd

    import sysid
    from vexatlab._io import atomic_write_bytes, atomic_write_text, json_text

    path = Path(recordings)
    if not path.is_file():
        _fail(ctx, f"RECORDINGS: file {recordings!r} does not exist")
    try:
        df = pd.read_csv(path)
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        _fail(ctx, f"RECORDINGS: {recordings!r} is not a readable CSV ({str(exc).splitlines()[0]})")
    except OSError as exc:
        _fail(ctx, f"RECORDINGS: cannot read {recordings!r} ({exc.strerror})")
    for name, option in ((input_col, "--input"), (output_col, "--output"),
                         (realisation_col, "--realisation-col"),
                         (velocity_col, "--velocity-col")):  # fmt: skip
        if name is not None and name not in df.columns:
            cols = ", ".join(str(c) for c in list(df.columns)[:12])
            _fail(ctx, f"{option}: unknown column {name!r}; available columns: {cols}")
    groups = [g for _, g in df.groupby(realisation_col, sort=False)]
    sizes = {len(g) for g in groups}
    if len(sizes) != 1:
        _fail(ctx, f"RECORDINGS: realisations differ in length ({min(sizes)}-{max(sizes)} rows)")
    if len(groups) < 3:
        _fail(ctx, f"--realisation-col: {len(groups)} realisation(s), at least 3 needed")

    def stack(name: str) -> np.ndarray:
        a = np.vstack([pd.to_numeric(g[name], errors="coerce").to_numpy(float) for g in groups])
        if not np.all(np.isfinite(a)):
            _fail(ctx, f"column {name!r}: NaN/inf or non-numeric cells; all must be finite")
        return a

    tcol = time_col or ("time_s" if "time_s" in df.columns else None)
    if time_col is not None and time_col not in df.columns:
        _fail(ctx, f"--time-col: unknown column {time_col!r}")
    try:
        if tcol is not None:
            t = stack(tcol)
            if not np.allclose(t, t[0], rtol=0.0, atol=1e-9 * max(1.0, float(np.abs(t).max()))):
                _fail(
                    ctx, f"time column {tcol!r}: the realisations are not sampled at the same times"
                )
            fs = sysid.fs_from_time(t[0])
            if fs_hz is not None and abs(fs_hz - fs) > FS_RTOL * fs:
                _fail(
                    ctx, f"--fs {fs_hz:.10g} Hz disagrees with time column {tcol!r} ({fs:.10g} Hz)"
                )
            t0 = float(t[0, 0])
        elif fs_hz is None:
            _fail(ctx, "no time column 'time_s' in RECORDINGS; give --time-col COL or --fs HZ")
        else:
            if not (math.isfinite(fs_hz) and fs_hz > 0):
                _fail(ctx, f"--fs: got {fs_hz!r}, must be a finite number > 0 Hz")
            fs, t0 = float(fs_hz), 0.0
        if not (math.isfinite(window_s) and window_s >= 0):
            _fail(ctx, f"--window-s: got {window_s!r}, must be >= 0 s")
        x = stack(input_col) * INPUT_SCALE_TO_M[input_unit]
        y = stack(output_col) * OUTPUT_SCALE_TO_N[output_unit]
        if not (math.isfinite(max_input_rms_m) and max_input_rms_m > 0):
            _fail(ctx, f"--max-input-rms-m: got {max_input_rms_m!r}, must be a number > 0 m")
        unit_warning = _check_input_magnitude(
            ctx, (x - x.mean(axis=0)).ravel(), input_unit, max_input_rms_m, input_col
        )
        if unit_warning:
            click.echo(f"Warning: {unit_warning}", err=True)
        v = None if velocity_col is None else stack(velocity_col) * INPUT_SCALE_TO_M[input_unit]
        result = sysid.ensemble_impedance(
            x, y, fs, xdot=v, window_samples=int(round(window_s * fs)), t0_s=t0
        )
    except sysid.SysIdInputError as exc:
        _fail(ctx, str(exc))

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _fail(ctx, f"--out: cannot create directory {out_dir!r} ({exc.strerror})")
    table = pd.DataFrame(
        {
            "time_s": result.time_s,
            "stiffness_N_per_m": result.stiffness,
            "damping_Ns_per_m": result.damping,
            "vaf": result.vaf,
            "stiffness_se_N_per_m": result.stiffness_se,
            "damping_se_Ns_per_m": result.damping_se,
        }
    )
    atomic_write_text(out / "time_varying.csv", table.to_csv(index=False, float_format="%.10g"))
    summary = {
        "n_realisations": result.n_realisations,
        "n_samples": int(result.time_s.size),
        "window_samples": result.window_samples,
        "stiffness_N_per_m_median": float(np.nanmedian(result.stiffness)),
        "damping_Ns_per_m_median": float(np.nanmedian(result.damping)),
        "vaf_median": float(np.nanmedian(result.vaf)),
        "settings": dict(
            result.settings,
            recordings=str(path),
            input=input_col,
            output=output_col,
            realisation_col=realisation_col,
            input_unit=input_unit,
            output_unit=output_unit,
            time_col=tcol,
            python=platform.python_version(),
            argv=sys.argv[1:],
        ),
    }
    atomic_write_text(out / "ensemble.json", json_text(summary))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = result.plot(label=f"{result.n_realisations} realisations")
    fig.suptitle(f"{path.name}: {output_col} / {input_col}", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150)
    plt.close(fig)
    atomic_write_bytes(out / "time_varying.png", buf.getvalue())
    click.echo(
        f"K(t) {np.nanmin(result.stiffness):.6g}..{np.nanmax(result.stiffness):.6g} N/m, "
        f"B(t) median {summary['damping_Ns_per_m_median']:.6g} N s/m, median VAF "
        f"{summary['vaf_median']:.4f} over {result.n_realisations} realisations; wrote {out}"
    )
