"""The one locator of the reference data: the bundled copy, or a folder the user gives.

The digitised experimental data ship with the package (``vexatlab/refdata/data/``, laid out
like the published reference-data folder). ``--reference-data DIR`` on the command line (the
``override`` argument here) replaces the whole folder; it is never searched for elsewhere and
a bad override is an error, never a silent fallback to the bundled copy.
"""

from __future__ import annotations

import functools
import hashlib
import os
from importlib import resources
from pathlib import Path
from typing import Any

from vexatlab.refdata.errors import ReferenceDataError

__all__ = [
    "BUNDLED",
    "bundled_root",
    "data_files",
    "reference_data_record",
    "reference_data_root",
    "reference_file",
]

#: ``source`` of :func:`reference_data_record` for the data shipped with the package.
BUNDLED = "bundled"
#: ``source`` of :func:`reference_data_record` for a folder given by the user.
DIRECTORY = "directory"


def bundled_root() -> Path:
    """The folder of the reference data shipped with the package.

    Returns
    -------
    Path
        ``<site-packages>/vexatlab/refdata/data`` (or the source tree's, for an editable
        install).

    Raises
    ------
    ReferenceDataError
        If the package was installed without its data (a broken install).
    """
    root = resources.files("vexatlab.refdata").joinpath("data")
    path = Path(str(root))
    if not path.is_dir() or not (path / "README.md").is_file():
        raise ReferenceDataError(
            f"{path}: the bundled reference data are missing (reinstall vexatlab)"
        )
    return path


def reference_data_root(override: str | os.PathLike[str] | None = None) -> Path:
    """The reference-data folder to read: ``override`` if given, else the bundled one.

    Parameters
    ----------
    override : path-like, optional
        A folder laid out like the bundled one (``kirsch1994/``, ``herzog-leonard2002/``, ...),
        e.g. from ``--reference-data DIR``.

    Returns
    -------
    Path
        The folder (``override`` as given, ``~`` expanded).

    Raises
    ------
    ReferenceDataError
        If ``override`` does not exist or is not a directory (never a silent fallback to the
        bundled data), or the bundled data are missing.
    """
    if override is None:
        return bundled_root()
    path = Path(override).expanduser()
    if not path.exists():
        raise ReferenceDataError(f"{path}: reference-data folder not found")
    if not path.is_dir():
        raise ReferenceDataError(f"{path}: reference-data folder is not a directory")
    return path


def reference_file(root: str | os.PathLike[str], relative: str) -> Path:
    """Path of one reference-data file below ``root``; a clear error if it is missing.

    Parameters
    ----------
    root : path-like
        A reference-data folder (see :func:`reference_data_root`).
    relative : str
        The file's path below it, e.g. ``"kirsch1994/fig_KirschBoskovRymer1994_Fig10.csv"``.

    Raises
    ------
    ReferenceDataError
        If the file does not exist.
    """
    path = Path(root) / relative
    if not path.is_file():
        raise ReferenceDataError(f"{path}: reference-data file not found")
    return path


def data_files(root: str | os.PathLike[str]) -> list[str]:
    """The data files (``*.csv``, at any depth) below ``root``, as sorted POSIX paths."""
    base = Path(root)
    return sorted(p.relative_to(base).as_posix() for p in base.rglob("*.csv") if p.is_file())


def _digest(root: Path) -> tuple[str, int]:
    h = hashlib.sha256()
    files = data_files(root)
    for rel in files:
        file_hash = hashlib.sha256((root / rel).read_bytes()).hexdigest()
        h.update(f"{rel}\0{file_hash}\n".encode())
    return h.hexdigest(), len(files)


#: ``sha256sum`` listing of the published reference data (``shared/reference-data``), shipped
#: beside the bundled copy: every use of the bundled data checks it (:func:`verify_bundled`).
CHECKSUMS_FILE = Path(__file__).with_name("SHA256SUMS")


def published_checksums() -> dict[str, str]:
    """Relative path -> sha256 of every published data file (:data:`CHECKSUMS_FILE`)."""
    out: dict[str, str] = {}
    for line in CHECKSUMS_FILE.read_text(encoding="ascii").splitlines():
        if line.strip():
            digest, name = line.split(maxsplit=1)
            out[name.strip()] = digest
    return out


def verify_bundled(root: Path) -> None:
    """Check the bundled data against the published checksums.

    Raises
    ------
    ReferenceDataError
        Naming the first file that is missing, extra or changed (a damaged install: a
        changed file would give a quietly different comparison).
    """
    expected = published_checksums()
    found = data_files(root)
    for name in sorted(set(expected) - set(found)):
        raise ReferenceDataError(f"{root / name}: bundled reference-data file missing; "
                                 "reinstall vexatlab")  # fmt: skip
    for name in found:
        if name not in expected:
            raise ReferenceDataError(f"{root / name}: not a published reference-data file "
                                     "(not in SHA256SUMS); reinstall vexatlab")  # fmt: skip
        digest = hashlib.sha256((root / name).read_bytes()).hexdigest()
        if digest != expected[name]:
            raise ReferenceDataError(
                f"{root / name}: bundled reference-data file changed (sha256 {digest[:12]}…, "
                f"published {expected[name][:12]}…); reinstall vexatlab"
            )


@functools.cache
def _bundled_digest(root: Path) -> tuple[str, int]:
    verify_bundled(root)
    return _digest(root)


def reference_data_record(override: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Provenance of the reference data used, for manifests.

    Parameters
    ----------
    override : path-like, optional
        As for :func:`reference_data_root`.

    Returns
    -------
    dict
        ``source`` (``"bundled"`` or ``"directory"``), ``path`` (only for a directory: its
        absolute path), ``sha256`` and ``n_files``. The hash is over every ``*.csv`` file below
        the folder: SHA-256 of the lines ``<relative path>\\0<sha256 of the file>\\n`` in sorted
        path order, so a byte-identical copy of the bundled data has the bundled hash.

    Raises
    ------
    ReferenceDataError
        As :func:`reference_data_root`.
    """
    root = reference_data_root(override)
    if override is None:
        sha, n = _bundled_digest(root)
        return {"source": BUNDLED, "sha256": sha, "n_files": n}
    sha, n = _digest(root)
    return {"source": DIRECTORY, "path": str(root.resolve()), "sha256": sha, "n_files": n}
