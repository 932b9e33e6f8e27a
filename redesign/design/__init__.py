"""Numerical methods: arrays in, arrays out, no knowledge of problem files.

LQR and its inverse (:mod:`.lqr`), pole and region placement (:mod:`.placement`,
:mod:`.min_norm_placement`), spectral-radius optimisation (:mod:`.spectral`,
:mod:`.robust`, :mod:`.polish`), digital redesign and its weightings
(:mod:`.digital`, :mod:`.weighting`, :mod:`.weighting_inputs`, :mod:`.weighting_search`,
:mod:`.weighting_polish`, :mod:`.robust_weighting`), output feedback
(:mod:`.dynamic`), limit cycles (:mod:`.limit_cycle`, :mod:`.nonlinear_loop`).
The problem kinds that call them are in :mod:`redesign.kinds`.
"""
