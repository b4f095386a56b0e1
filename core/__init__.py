"""carga's pure navigation library: geometry, robot model, maps, planning, control, simulation.

``core`` imports nothing of ``server`` or ``web``, does no network or device I/O and is
deterministic for a given seed.
"""
