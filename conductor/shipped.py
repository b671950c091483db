"""Configs and scripts shipped with Conductor, found by name: ``conductor run mini_hubo_mujoco walk``.

The repository's ``configs/`` and ``scripts/`` folders are installed as the
packages ``conductor_configs`` and ``conductor_scripts`` (``setup.cfg``), so a
wheel install has them too. :func:`find` prefers a path that exists; a bare
name (no folder) that is not a file is looked up among the shipped ones, with
or without its suffix.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path
from typing import Literal

Kind = Literal["config", "script"]

#: Package and file suffix of each kind.
PACKAGES: dict[str, tuple[str, str]] = {
    "config": ("conductor_configs", ".yaml"),
    "script": ("conductor_scripts", ".py"),
}


def shipped_dir(kind: Kind) -> Path | None:
    """The installed folder of shipped configs or scripts, or None when not installed."""
    try:
        return Path(str(importlib.resources.files(PACKAGES[kind][0])))
    except ModuleNotFoundError:
        return None


def shipped_names(kind: Kind) -> list[str]:
    """Names of the shipped configs or scripts (file stems)."""
    folder, suffix = shipped_dir(kind), PACKAGES[kind][1]
    return sorted(p.stem for p in folder.glob(f"*{suffix}") if p.stem != "__init__") if folder else []


def find(kind: Kind, name: str | Path) -> Path:
    """``name`` if it exists, else the shipped file of that name, else ``name`` unchanged (the caller reports it)."""
    path = Path(name)
    folder, suffix = shipped_dir(kind), PACKAGES[kind][1]
    if path.exists() or folder is None or len(path.parts) != 1:
        return path
    shipped = folder / (path.name if path.suffix == suffix else path.name + suffix)
    return shipped if shipped.is_file() else path


def not_found(kind: Kind, name: str | Path) -> str:
    """The message for a config or script that is neither a file nor shipped."""
    names = shipped_names(kind)
    return f"{name}: no such {kind} file, and no shipped {kind} of that name (shipped: {', '.join(names) or 'none'})"
