"""Weight solvers: a cage -> harmonic coordinates on a mesh of its interior."""
