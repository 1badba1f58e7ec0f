"""Physical constants shared by the library, the scenes and the benchmarks."""

G = 9.81  # m/s^2: gravitational acceleration of every scene (and the closed forms they check)
