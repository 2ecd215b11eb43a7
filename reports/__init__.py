"""Paper tables, figures and the HTML report."""
