"""Static equilibria: the GSH elastic energy minimised by Newton, with a continuation (load
path) where a direct solve fails; a manufactured solution for its convergence tests."""
