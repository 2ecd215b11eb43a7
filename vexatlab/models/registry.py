"""The model registry: every model vexatlab can simulate, and the one compiled dispatch.

A model is registered by one entry in :data:`MODELS` and one branch in each of the two
compiled dispatch functions below (the numba idiom for calling one of several compiled
kernels: an integer ``kind``, the model's position in :data:`MODELS`). Nothing outside
:mod:`vexatlab.models` and :mod:`vexatlab.simulation` uses the kind numbers; everything else
asks this module by name (:func:`get`, :func:`names`).
"""

from __future__ import annotations

import tomllib
from os import PathLike
from pathlib import Path
from typing import Any

from numba import njit

from vexatlab.models import ModelError
from vexatlab.models import degroote2016 as _degroote2016
from vexatlab.models import ehtm as _ehtm
from vexatlab.models import hill as _hill
from vexatlab.models import spring_damper as _spring_damper
from vexatlab.models import thelen2003 as _thelen2003
from vexatlab.models import vexat as _vexat
from vexatlab.models.contract import Model
from vexatlab.models.jacobians import hill_jacobian_cached, vexat_jacobian_cached
from vexatlab.models.muscles import HILL, VEXAT

#: The registered models, in the order every command, table and figure lists them.
MODELS: tuple[Model, ...] = (
    VEXAT,
    HILL,
    _spring_damper.MODEL,
    _ehtm.MODEL,
    _degroote2016.MODEL,
    _thelen2003.MODEL,
)

#: Curve-cache slots that serve every registered model (one scratch array per trial).
CACHE_SIZE = max(1, *(m.cache_size for m in MODELS))


@njit(cache=True, _nrt=False)
def model_evaluate(kind, y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    """Call the ``evaluate`` kernel of model ``kind`` (see :mod:`vexatlab.models.contract`);
    False for an unknown kind."""
    if kind == 0:
        _vexat.vexat_evaluate_cached(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 1:
        _hill.hill_evaluate_cached(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 2:
        _spring_damper.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 3:
        _ehtm.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 4:
        _degroote2016.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    elif kind == 5:
        _thelen2003.evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    else:
        return False
    return True


@njit(cache=True, _nrt=False)
def model_jacobian(kind, y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """Call the ``jacobian`` kernel of model ``kind``; False: no analytic Jacobian here."""
    if kind == 0:
        return vexat_jacobian_cached(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 1:
        return hill_jacobian_cached(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 2:
        return _spring_damper.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 3:
        return _ehtm.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    if kind == 4:
        return _degroote2016.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp,
                                      dfddlp)  # fmt: skip
    if kind == 5:
        return _thelen2003.jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp)
    return False


def names(parameter_type: type | None = None) -> tuple[str, ...]:
    """Registered model names, in registry order (only those whose parameter schema is
    ``parameter_type`` or a subclass of it, when given)."""
    return tuple(
        m.name
        for m in MODELS
        if parameter_type is None or issubclass(m.parameter_type, parameter_type)
    )


def get(name: str) -> Model:
    """The registered model called ``name``.

    Raises
    ------
    ModelError
        Naming the registered models, if there is none of that name.
    """
    for m in MODELS:
        if m.name == name:
            return m
    raise ModelError(f"model = {name!r} is not registered; registered models: {', '.join(names())}")


def kind(name: str) -> int:
    """The compiled dispatch number of a registered model (simulator use only)."""
    return names().index(get(name).name)


def model_of(params: Any) -> str | None:
    """The model a parameter set names (``params.model``), else the one registered model whose
    schema it is; None when that is ambiguous or there is none."""
    named = getattr(params, "model", None)
    if isinstance(named, str):
        return named
    owners = [m.name for m in MODELS if type(params) is m.parameter_type]
    return owners[0] if len(owners) == 1 else None


def title(name: str) -> str:
    """Table/figure label of a model (the name itself for an unregistered one)."""
    try:
        return get(name).title
    except ModelError:
        return name


def load_parameters(path: str | PathLike[str]) -> Any:
    """Read a parameter file of any registered model.

    A file with a ``[muscle]`` table is a :class:`~vexatlab.params.MuscleParameters` set (VEXAT
    and Hill); any other file names its model in a top-level ``model = "NAME"`` key and is read
    by that model's parameter schema (``parameter_type.from_dict``).

    Raises
    ------
    ValueError
        If the file cannot be read, is not TOML, or does not validate; the message names the
        file (and the model's allowed keys).
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{p}: parameter file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read the parameter file: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: not a valid TOML file: {exc}") from None
    if "muscle" in data:
        from vexatlab.params import MuscleParameters
        from vexatlab.params.muscle import from_dict

        params = from_dict(data, source=str(p))
        allowed = names(MuscleParameters)
        if params.model not in allowed:
            raise ValueError(
                f"{p}: [muscle] model = {params.model!r}; allowed: {', '.join(allowed)}"
            )
        return params
    name = data.get("model")
    if not isinstance(name, str):
        raise ValueError(
            f"{p}: no [muscle] table and no top-level model = \"NAME\" key; registered models: "
            f"{', '.join(names())}"
        )
    try:
        model = get(name)
    except ModelError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return model.parameter_type.from_dict(data, source=str(p))


__all__ = [
    "CACHE_SIZE", "MODELS", "get", "kind", "load_parameters", "model_of", "names", "title",
]  # fmt: skip
