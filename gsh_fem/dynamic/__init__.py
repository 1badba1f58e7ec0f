"""Time-stepped GSH: the problem (problem.py) with its options, loading, equations (forms.py,
residual.py), Newton solver, moving frame, history and observables; steps (stepping.py),
checkpoints, staged bodies, the filling and pouring recipes, output fields."""
