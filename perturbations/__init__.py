"""Stochastic length-perturbation waveforms (Kirsch, Boskov & Rymer 1994 protocol)."""
