"""Scripts shipped with Conductor: the programs ``conductor run CONFIG SCRIPT`` executes.

Installed as ``conductor_scripts``, so ``conductor run CONFIG NAME`` finds
``NAME.py`` here when NAME is not a file (``conductor.shipped``). Each defines
``build(ctx)`` (``conductor.script``); they are loaded from their file, not imported.
"""
