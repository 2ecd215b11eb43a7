"""Model fitting (paper Appendix B): one module per fit.

* :mod:`~vexatlab.fitting.tendon_damping` — U from Netti et al. 1996.
* :mod:`~vexatlab.fitting.titin_geometry` — Trombitás 1998 lines, Table 2.
* :mod:`~vexatlab.fitting.passive_force_length` — f^PE from Herzog & Leonard 2002.
* :mod:`~vexatlab.fitting.crossbridge` — k̃x, β̃x from Kirsch et al. 1994.
* :mod:`~vexatlab.fitting.titin_actin` — β_A^PEVK (and Q) from Herzog & Leonard 2002.
* :mod:`~vexatlab.fitting.architecture` — a parameter set from five architectural numbers.

Each fit reads the reference data (:mod:`vexatlab.refdata`: the bundled data, or a folder
given by the caller) and returns a frozen result object with ``to_dict()`` and
``parameter_updates()``.
"""
