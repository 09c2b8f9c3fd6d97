"""Wheelset finite-element model: geometry, mesh, FE operators (M, K and the Eulerian matrices),
free-free modes, stress modes and the cached modal model handed to the simulation."""
