"""Boundary conditions: supports, tractions and springs (static), slip and periodic
constraints, Coulomb walls."""
