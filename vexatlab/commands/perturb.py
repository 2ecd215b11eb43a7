"""`vexatlab perturb`: write the Kirsch stochastic length waveforms (CSV, manifest, PNG)."""

from __future__ import annotations

import io
import json
import platform
import sys
from pathlib import Path

import click

DEFAULT_AMPLITUDES = "0.4,0.8,1.6"
DEFAULT_BANDWIDTHS = "15,35,90"

#: most samples per waveform (waveforms.csv holds two columns per waveform: 1 M samples of the
#: nine default waveforms are about 350 MB, 50 min at 333 Hz)
MAX_SAMPLES = 1_000_000


def _fail(ctx: click.Context, message: str) -> None:
    click.echo(f"Error: {message}", err=True)
    ctx.exit(2)


def _float_list(ctx: click.Context, param: click.Parameter, value: str) -> list[float]:
    try:
        items = [float(v) for v in value.split(",") if v.strip()]
    except ValueError:
        raise click.BadParameter(
            f"got {value!r}; expected comma-separated numbers, e.g. 0.4,0.8,1.6"
        ) from None
    if not items:
        raise click.BadParameter(f"got {value!r}; give at least one number")
    return items


@click.command(name="perturb")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Output directory (created if missing).",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of numpy.random.default_rng for the single base vector.",
)
@click.option(
    "--fs", "fs_hz", default=333.0, show_default=True, type=float, help="Sample rate in Hz."
)
@click.option(
    "--samples",
    "n_samples",
    default=2048,
    show_default=True,
    type=int,
    help=f"Samples per waveform (at most {MAX_SAMPLES}).",
)
@click.option(
    "--padding",
    default=200,
    show_default=True,
    type=int,
    help="Leading zero samples (trailing: padding + 1).",
)
@click.option(
    "--amplitudes-mm",
    default=DEFAULT_AMPLITUDES,
    show_default=True,
    callback=_float_list,
    help="Comma-separated amplitudes in mm.",
)
@click.option(
    "--bandwidths-hz",
    default=DEFAULT_BANDWIDTHS,
    show_default=True,
    callback=_float_list,
    help="Comma-separated Butterworth cut-offs in Hz.",
)
@click.option(
    "--variant",
    default="reference",
    show_default=True,
    type=click.Choice(["reference", "paper"]),
    help="reference: randn + signed-max scaling; paper: uniform [-1,1] + range scaling.",
)
@click.option(
    "--derivative",
    default="correct",
    show_default=True,
    type=click.Choice(["correct", "reference"]),
    help="Spectral derivative for the velocities (reference: one-bin shift).",
)
@click.option(
    "--time-grid",
    default="reference",
    show_default=True,
    type=click.Choice(["reference", "uniform"]),
    help="reference: step (N/fs)/(N-1); uniform: step 1/fs.",
)
@click.pass_context
def command(
    ctx: click.Context,
    out_dir: str,
    seed: int,
    fs_hz: float,
    n_samples: int,
    padding: int,
    amplitudes_mm: list[float],
    bandwidths_hz: list[float],
    variant: str,
    derivative: str,
    time_grid: str,
) -> None:
    """Generate the stochastic length waveforms of Kirsch et al. (1994) as built by the
    reference code of Millard et al. (2023): waveforms.csv, manifest.json, waveforms.png."""
    import perturbations
    from vexatlab._io import atomic_write_bytes as _atomic_write_bytes
    from vexatlab._io import atomic_write_text as _atomic_write_text
    from vexatlab._io import csv_text

    if n_samples > MAX_SAMPLES:
        n_values = n_samples * (1 + 2 * len(amplitudes_mm) * len(bandwidths_hz))
        _fail(
            ctx,
            f"--samples: got {n_samples}, at most {MAX_SAMPLES} samples per waveform "
            f"(waveforms.csv would hold {n_values} values)",
        )
        return
    try:
        ws = perturbations.reference_waveforms(
            seed=seed,
            fs_hz=fs_hz,
            n_samples=n_samples,
            padding=padding,
            amplitudes_mm=tuple(amplitudes_mm),
            bandwidths_hz=tuple(bandwidths_hz),
            variant=variant,
            time_grid_kind=time_grid,
            derivative=derivative,
        )
    except perturbations.PerturbationInputError as exc:
        _fail(ctx, str(exc))
        return
    labels = [w.label for w in ws.waveforms]
    if len(set(labels)) != len(labels):
        _fail(ctx, "amplitudes-mm/bandwidths-hz: duplicate values give duplicate columns")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _fail(ctx, f"--out: cannot create directory {out_dir!r} ({exc.strerror})")
    df = ws.to_dataframe()
    _atomic_write_text(out / "waveforms.csv", csv_text(df, "%.12g"))
    manifest = {
        "command": "vexatlab perturb",
        "options": {
            "out": str(out),
            "seed": seed,
            "fs_hz": fs_hz,
            "samples": n_samples,
            "padding": padding,
            "amplitudes_mm": amplitudes_mm,
            "bandwidths_hz": bandwidths_hz,
            "variant": variant,
            "derivative": derivative,
            "time_grid": time_grid,
        },
        "variant": variant,
        "seed": seed,
        "settings": ws.settings,
        "columns": list(df.columns),
        "files": ["waveforms.csv", "manifest.json", "waveforms.png"],
        "note": "numpy default_rng stream: MATLAB rng(0, twister) randn is not reproducible",
        "python": platform.python_version(),
        "versions": ws.settings["versions"],
        "argv": sys.argv[1:],
    }
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = perturbations.plot_waveforms(ws)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150)
    plt.close(fig)
    _atomic_write_bytes(out / "waveforms.png", buf.getvalue())
    _atomic_write_text(out / "manifest.json", json.dumps(manifest, indent=2) + "\n")
    click.echo(f"wrote {len(ws.waveforms)} waveforms to {out}")
