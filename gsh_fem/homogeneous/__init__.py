"""Homogeneous (mesh-free) samples: the element test, lab programmes (soil tests), waves and
the stability of uniform states."""
