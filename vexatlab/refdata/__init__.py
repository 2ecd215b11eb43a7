"""The digitised experimental data, bundled with the package, and their readers.

The data (small CSV files of published figures, recordings and tables, with their README and
sources) live in ``vexatlab/refdata/data/`` and ship with every install. ``--reference-data
DIR`` replaces them with a folder laid out the same way.

Public API
----------
reference_data_root, bundled_root, reference_file, reference_data_record, data_files
    The one locator (:mod:`vexatlab.refdata.locate`).
ReferenceDataError
    The one error class (a :class:`ValueError`; the message names the file and line).
read_format_a, read_format_b, read_format_c, read_format_d, sorted_by_x
    The one reader per file format (:mod:`vexatlab.refdata.formats`).

Per-study readers: :mod:`~vexatlab.refdata.kirsch1994` (Figs. 3, 9, 10, 12),
:mod:`~vexatlab.refdata.herzog_leonard2002` (trial traces, start length),
:mod:`~vexatlab.refdata.leonard2010` (failure points, envelopes) and
:mod:`~vexatlab.refdata.prado2005` (titin isoform table).
"""

from vexatlab.refdata.errors import ReferenceDataError
from vexatlab.refdata.formats import (
    read_format_a,
    read_format_b,
    read_format_c,
    read_format_d,
    sorted_by_x,
)
from vexatlab.refdata.locate import (
    BUNDLED,
    bundled_root,
    data_files,
    reference_data_record,
    reference_data_root,
    reference_file,
)

__all__ = [
    "BUNDLED",
    "ReferenceDataError",
    "bundled_root",
    "data_files",
    "read_format_a",
    "read_format_b",
    "read_format_c",
    "read_format_d",
    "reference_data_record",
    "reference_data_root",
    "reference_file",
    "sorted_by_x",
]
