"""System identification: Welch frequency responses, coherence, band selection, fits, VAF."""
