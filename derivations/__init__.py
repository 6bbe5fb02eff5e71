"""The models, as SymPy geometry and energy: one module per system.

Each module's ``model()`` returns plain data (frames, coordinates, bodies, potential energy,
applied forces, inputs, parameters); the engine in :mod:`pendgen.mechanics` derives the
equations from it.
"""
