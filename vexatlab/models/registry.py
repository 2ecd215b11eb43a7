"""The model registry: every model vexatlab can simulate, and the one compiled dispatch.

A built-in model is registered by one entry in :data:`BUILTIN_MODELS`, its kind number in
:data:`_COMPILED_KINDS` and one branch in each of the two compiled dispatch functions below (the
numba idiom for calling one of several compiled kernels: an integer ``kind``). A model from
outside the package (an entry point in the group ``vexatlab.models``, or ``--model-file
PATH.py`` for one run; :mod:`vexatlab.models.plugins`) is registered by :func:`register` and
called through the addresses of its kernels compiled as C callbacks (kind
:data:`KIND_PLUGIN`): the integrator stays compiled once for every model set.

Nothing outside :mod:`vexatlab.models` and :mod:`vexatlab.simulation` uses the kind numbers or
the addresses; everything else asks this module by name (:func:`get`, :func:`names`). A
registered model without a compiled kernel is an error naming it before any step
(:func:`dispatch`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

from numba import njit

from vexatlab.models import ModelError
from vexatlab.models import degroote2016 as _degroote2016
from vexatlab.models import ehtm as _ehtm
from vexatlab.models import hill as _hill
from vexatlab.models import plugins as _plugins
from vexatlab.models import spring_damper as _spring_damper
from vexatlab.models import thelen2003 as _thelen2003
from vexatlab.models import vexat as _vexat
from vexatlab.models.contract import Model
from vexatlab.models.jacobians import hill_jacobian_cached, vexat_jacobian_cached
from vexatlab.models.muscles import HILL, VEXAT
from vexatlab.models.plugins import call_plugin_evaluate, call_plugin_jacobian

#: The models that ship with vexatlab, in the order every command, table and figure lists them.
BUILTIN_MODELS: tuple[Model, ...] = (
    VEXAT,
    HILL,
    _spring_damper.MODEL,
    _ehtm.MODEL,
    _degroote2016.MODEL,
    _thelen2003.MODEL,
)

#: Kind numbers of the models compiled into :func:`model_evaluate` and :func:`model_jacobian`.
_COMPILED_KINDS: dict[str, int] = {
    "vexat": 0, "hill": 1, "spring-damper": 2, "ehtm": 3, "degroote2016": 4, "thelen2003": 5,
}  # fmt: skip

#: The kind of a model from outside the package: called through its kernels' addresses.
KIND_PLUGIN = -1


@dataclass(frozen=True)
class PluginEntry:
    """A registered model from outside the package and its compiled kernels.

    Attributes
    ----------
    model : Model
    kernels : vexatlab.models.plugins.PluginKernels
        Its module, source hash, origin and (once compiled) kernel addresses.
    """

    model: Model
    kernels: _plugins.PluginKernels


_PLUGINS: dict[str, PluginEntry] = {}

#: The registered models: the built-in ones, then those registered by :func:`register`.
MODELS: tuple[Model, ...] = BUILTIN_MODELS


def _cache_size_of(models: tuple[Model, ...]) -> int:
    return max(1, *(int(m.cache_size) for m in models))


#: Curve-cache slots that serve every registered model (one scratch array per trial); updated
#: by :func:`register` (read it as ``registry.CACHE_SIZE`` or :func:`cache_size`).
CACHE_SIZE = _cache_size_of(MODELS)


def cache_size() -> int:
    """Curve-cache slots that serve every registered model (:data:`CACHE_SIZE`)."""
    return CACHE_SIZE


@njit(cache=True, _nrt=False)
def model_evaluate(kind, address, y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    """Call the ``evaluate`` kernel of model ``kind`` (see :mod:`vexatlab.models.contract`;
    a plugin's through its C-callback ``address``); False for an unknown kind."""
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
    elif kind == KIND_PLUGIN and address != 0:
        call_plugin_evaluate(address, y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off)
    else:
        return False
    return True


@njit(cache=True, _nrt=False)
def model_jacobian(kind, address, y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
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
    if kind == KIND_PLUGIN and address != 0:
        return call_plugin_jacobian(address, y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp,
                                    dfddlp)  # fmt: skip
    return False


@dataclass(frozen=True)
class Dispatch:
    """How the compiled code calls one model: its kind and (plugins) kernel addresses."""

    kind: int
    evaluate_address: int = 0
    jacobian_address: int = 0


def dispatch(name: str) -> Dispatch:
    """The compiled dispatch of a registered model; compiles (or loads from the kernel cache)
    a plugin's kernels on first use.

    Raises
    ------
    ModelError
        If ``name`` is not registered, or is registered without a compiled kernel (a built-in
        model missing from :func:`model_evaluate`): simulating it would integrate a derivative
        no kernel writes.
    """
    model = get(name)
    if model.name in _COMPILED_KINDS:
        return Dispatch(_COMPILED_KINDS[model.name])
    entry = _PLUGINS.get(model.name)
    if entry is None:
        raise ModelError(
            f"model {model.name!r} is registered but has no compiled kernel: it is neither in "
            "the built-in dispatch (vexatlab/models/registry.py, model_evaluate) nor registered "
            "with its kernels (registry.register); it cannot be simulated"
        )
    evaluate_address, jacobian_address = entry.kernels.addresses()
    return Dispatch(KIND_PLUGIN, evaluate_address, jacobian_address)


def register(module: Any, origin: str) -> Model:
    """Register the model of a module written against :mod:`vexatlab.models.contract`.

    The module defines ``MODEL`` (a :class:`~vexatlab.models.contract.Model` instance) and the
    compiled kernels ``evaluate`` and ``jacobian``; ``origin`` says where it came from (for
    messages and provenance). Registering the same source again is a no-op.

    Raises
    ------
    ModelError
        If the module does not meet the contract (naming what is missing), or another model of
        that name is registered.
    """
    global MODELS, CACHE_SIZE
    kernels = _plugins.plugin_kernels(module, origin)
    model = kernels.model
    known = _PLUGINS.get(model.name)
    if known is not None and known.kernels.source_sha256 == kernels.source_sha256:
        return known.model
    if model.name in names():
        where = known.kernels.origin if known is not None else "built in"
        raise ModelError(
            f"model = {model.name!r} ({origin}) is already registered ({where}); rename it "
            "(Model.name)"
        )
    _PLUGINS[model.name] = PluginEntry(model, kernels)
    MODELS = (*MODELS, model)
    CACHE_SIZE = _cache_size_of(MODELS)
    return model


def load_model_file(path: str | PathLike[str]) -> Model:
    """Register the model of a Python file (``--model-file PATH.py``) for this process and the
    worker processes it starts (:data:`vexatlab.models.plugins.MODEL_FILES_ENV`).

    Raises
    ------
    ModelError
        If the file cannot be imported or does not meet the contract.
    """
    module, origin = _plugins.import_model_file(path)
    model = register(module, origin)
    _plugins.export_model_file(path)
    return model


def source_hash(name: str) -> str | None:
    """sha256 of the source of a model from outside the package (None for a built-in one):
    part of its trials' cache keys, so an edited model never reuses stale results."""
    entry = _PLUGINS.get(name)
    return None if entry is None else entry.kernels.source_sha256


def origin(name: str) -> str:
    """Where a registered model comes from: ``"built in"``, its entry point or its file."""
    entry = _PLUGINS.get(get(name).name)
    return "built in" if entry is None else entry.kernels.origin


def _load_installed_plugins() -> None:
    """Register the entry points of the group ``vexatlab.models`` and the model files of
    :data:`~vexatlab.models.plugins.MODEL_FILES_ENV`; one that fails is a warning naming it
    (the other models stay usable)."""
    for module, where in _plugins.entry_point_modules():
        try:
            register(module, where)
        except ModelError as exc:
            _plugins.warn(f"model plugin {where} not registered: {exc}")
    for path in _plugins.exported_model_files():
        try:
            module, where = _plugins.import_model_file(path)
            register(module, where)
        except ModelError as exc:
            _plugins.warn(f"model file {path} not registered: {exc}")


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
    """The compiled dispatch number of a registered model (simulator use only;
    :data:`KIND_PLUGIN` for a model from outside the package); see :func:`dispatch`."""
    return dispatch(name).kind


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
        file (and the model's allowed keys). A length no muscle can have (millimetres given
        as metres) does not validate (:func:`~vexatlab.params.validation.
        check_plausible_lengths`; a ``[muscle]`` set checks its own on construction).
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
    from vexatlab.params.validation import check_plausible_lengths

    name = data.get("model")
    if not isinstance(name, str):
        raise ValueError(
            f'{p}: no [muscle] table and no top-level model = "NAME" key; registered models: '
            f"{', '.join(names())}"
        )
    try:
        model = get(name)
    except ModelError as exc:
        raise ValueError(f"{p}: {exc}") from None
    params = model.parameter_type.from_dict(data, source=str(p))
    check_plausible_lengths(params, f"{p}: ")  # lengths in mm read as m (every schema)
    return params


_load_installed_plugins()

__all__ = [
    "BUILTIN_MODELS", "CACHE_SIZE", "KIND_PLUGIN", "MODELS", "Dispatch", "cache_size",
    "dispatch", "get", "kind", "load_model_file", "load_parameters", "model_of", "names",
    "origin", "register", "source_hash", "title",
]  # fmt: skip
