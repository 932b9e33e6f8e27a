"""Structured tuning: a fixed controller structure's tunables against several goals over
several plants (:mod:`.structures`, :mod:`.loop`, :mod:`.goals`, :mod:`.margins`,
:mod:`.nonsmooth`, :mod:`.tuner`)."""
