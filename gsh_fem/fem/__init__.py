"""FEM plumbing: domains and meshes, probes, PETSc solver settings, assembly with constraints,
fields at quadrature points."""
