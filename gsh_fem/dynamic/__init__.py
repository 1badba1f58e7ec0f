"""Time-stepped GSH: the problem and its forms, steps and their history, checkpoints, staged
bodies, the filling and pouring recipes, output fields."""
