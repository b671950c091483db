"""Packaging: every Python package folder is listed in setup.cfg, and import names are prefixed."""

from __future__ import annotations

import configparser
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"conductor": "conductor", "platforms": "conductor_platforms", "algorithms": "conductor_algorithms",
           "drivers": "conductor_drivers"}


def test_every_package_folder_is_listed():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    listed = set(cfg["options"]["packages"].split())
    found = set()
    for folder, name in FOLDERS.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder).parts
            found.add(".".join((name, *rel)))
    assert found == listed, f"setup.cfg [options] packages differs: missing {found - listed}, stale {listed - found}"


def test_package_dir_maps_folders_to_prefixed_names():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    mapping = dict(line.split(" = ") for line in cfg["options"]["package_dir"].strip().splitlines())
    assert mapping == {name: folder for folder, name in FOLDERS.items()}
