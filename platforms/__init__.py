"""Robot declarations: Mini-Hubo, Hubo2+ and DRC-Hubo, each a ``PLATFORM`` built from one spec.

See ``docs/platforms.md``. ``python -m conductor_platforms.urdf_builder`` regenerates ``urdf/*.urdf``.
"""
