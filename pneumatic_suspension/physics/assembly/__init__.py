"""Components assembled: the circuit of chambers and connectors, its right-hand side and
Jacobian compiled, and the same kernels unrolled for one small topology."""
