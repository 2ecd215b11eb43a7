"""Simulation internals: the prescribed-path vector field (:mod:`.system`) and the compiled
stiff integrator (:mod:`.rosenbrock`). The public entry point is :mod:`vexatlab.simulate`."""
