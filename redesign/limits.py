"""Every limit of the toolkit in one place: magnitudes of inputs and budgets of work.

Problem files and ``--set`` values beyond these are bad input (exit code 2,
one line naming the field); numerical work that runs out of its budget ends
in a result that says so (``failed``, or a simulation ``undetermined``),
never in a hang or an exhausted memory. The same table is in
``docs/problem-files.md`` ("Limits").
"""

#: Largest magnitudes accepted for the design quantities of the kinds: far beyond any
#: physical design, small enough that matrix exponentials and Riccati solvers stay finite.
#: ``parameter``: the magnitude of a built-in plant's physical parameters (inertias,
#: gains, momenta); its time constants and periods are times.
LIMITS = {"time": 1e4, "weight": 1e15, "gain": 1e12, "pole": 1e9, "parameter": 1e15}

#: Budgets of work. ``grid_points``: points of one sweep, or of one dense grid
#: (a 1e6-point sweep of 0.05 s each is 14 CPU-hours); ``list_items``: entries of
#: any list in a ``[design]`` (rows, cases, gammas, starts, ...);
#: ``sweep_points``: grid points of one ``redesign sweep``;
#: ``simulation_evaluations``: right-hand-side evaluations of one nonlinear
#: simulation, and ``simulation_segments``: integrator restarts (sampling instants
#: and gimbal-rate reversals) of one simulation, together about 4 s of CPU (the
#: named problems need under 1.5e5 and 500); ``reference_evaluations``: those of the
#: Radau run that checks a simulation (interpreted Python, about 5 s);
#: ``simulation_points``: samples kept per signal; ``locus_points``: parameter values
#: of one root-locus table (a row per root each).
BUDGETS = {"grid_points": 2_000_000, "sweep_points": 100_000, "list_items": 1000,
           "simulation_evaluations": 5_000_000, "simulation_segments": 50_000,
           "reference_evaluations": 200_000, "simulation_points": 400_001,
           "locus_points": 20_001}
