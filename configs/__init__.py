"""Run configs shipped with Conductor: one YAML file per platform-and-driver choice.

Installed as ``conductor_configs``, so ``conductor run NAME ...`` finds
``NAME.yaml`` here when NAME is not a file (``conductor.shipped``).
"""
