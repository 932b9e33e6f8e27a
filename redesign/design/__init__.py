"""Numerical methods: arrays in, arrays out, no knowledge of problem files.

LQR and its inverse (:mod:`.lqr`), pole and region placement (:mod:`.placement`,
:mod:`.min_norm_placement`), spectral-radius optimisation (:mod:`.spectral`,
:mod:`.robust`, :mod:`.polish`), digital redesign and its weightings
(:mod:`.digital`, the subpackage :mod:`.weighting`: its closed form and one-input
search, :mod:`.weighting.inputs`, :mod:`.weighting.search`, :mod:`.weighting.polish`,
:mod:`.weighting.robust`), output feedback
(:mod:`.dynamic`), limit cycles (:mod:`.limit_cycle`, :mod:`.nonlinear_loop`).
The problem kinds that call them are in :mod:`redesign.kinds`.
"""
