"""Problem kinds: validate a problem file's [design], call a method, assemble a verified Result.

One module per family (the registry, :mod:`redesign.problems.registry`, maps each
kind name to its class or module). The numerical methods they call, arrays in and
arrays out with no knowledge of problem files, are in :mod:`redesign.design`.
"""
