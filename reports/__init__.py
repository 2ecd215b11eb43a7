"""Paper tables, figures and the HTML report of the Kirsch 1994 study.

Public API
----------
summarise, read_trials, write_summary
    trials.csv -> summary.csv (spec kirsch1994.md §5.2).
write_paper_tables, paper_comparison
    Tables 4 and 5 in the paper's layout (CSV, HTML, TeX) and every model cell beside the paper.
write_kirsch_figures
    Figs. 5, 6, 16, 7 and 8 (PNG).
write_study_outputs
    Tables, comparison and figures of a study directory.
build_report, Section
    Everything above plus ``report.html`` for a study directory (extra sections: see
    :mod:`reports.html`).
KirschData
    The Kirsch et al. (1994) digitised series the figures overlay, parsed by the caller
    (``reports`` reads no reference-data file).
"""

from reports.kirsch_data import KirschData
from reports.summary import read_trials, summarise, write_summary
from reports.tables import paper_comparison, write_paper_tables

__all__ = [
    "KirschData",
    "Section",
    "build_report",
    "paper_comparison",
    "read_trials",
    "summarise",
    "write_kirsch_figures",
    "write_paper_tables",
    "write_study_outputs",
    "write_summary",
]


def __getattr__(name: str) -> object:
    """Lazy imports keep matplotlib and jinja2 out of ``import reports``."""
    if name in ("build_report", "write_study_outputs", "Section"):
        from reports import html

        return getattr(html, name)
    if name == "write_kirsch_figures":
        from reports.figures_kirsch import write_kirsch_figures

        return write_kirsch_figures
    raise AttributeError(f"module 'reports' has no attribute {name!r}")
