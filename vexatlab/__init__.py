"""vexatlab: a system-identification workbench for muscle models.

Reproduces and extends Millard, Franklin & Herzog (eLife 2023), "A three filament mechanistic
model of musculotendon force and impedance": the VEXAT and Hill musculotendon models,
stochastic length perturbations, Welch frequency responses and spring-damper fits.
"""

__version__ = "0.1.0"
