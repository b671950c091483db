"""The dependency direction, checked on every module's imports (parsed, never imported).

- Driver-side code never imports emulator code: not a tier's ``emulator``
  package, not ``conductor_drivers.emulation``.
- An emulator imports of its tier only the modules both sides share (codecs,
  packets, control tables, board tables, wire timing), and of the virtual tier
  only the physics worlds, never a driver.
- Shared modules import only shared modules of their tier, so nothing reaches
  the other side through them.
- ``conductor_drivers.emulation`` imports no tier at all; algorithms and the
  core import no driver.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"conductor": ROOT / "conductor", "conductor_algorithms": ROOT / "algorithms",
            "conductor_drivers": ROOT / "drivers", "conductor_platforms": ROOT / "platforms"}
#: Modules of each wire tier that both the driver and the emulator may import.
SHARED = {
    "conductor_drivers.dynamixel": {"packets", "protocol", "protocol1", "protocol2", "status_error", "control_table",
                                    "models", "sensor_node", "timing", "calibration", "joint_map"},
    "conductor_drivers.hubo_can": {"frame", "codec", "status", "sensors", "commands", "busload", "transport", "tables",
                                   "dbc"},
}
EMULATION = "conductor_drivers.emulation"
#: Modules of the virtual tier an emulator may use: the physics worlds, not the drivers.
WORLDS = {f"conductor_drivers.sim.{m}" for m in ("world", "base_world", "mujoco_world", "pybullet_world", "gains",
                                                 "terrain")}


def module_names() -> dict[str, Path]:
    """Every module of the four packages by dotted name."""
    out = {}
    for package, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = path.relative_to(folder).with_suffix("").parts
            name = ".".join((package, *parts))
            out[name.removesuffix(".__init__")] = path
    return out


MODULES = module_names()


def imports_of(name: str, path: Path) -> set[str]:
    """The modules of the four packages that ``name`` imports anywhere in its body (lazy imports too)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        found |= {t for t in targets if t in MODULES}
    return found


def side(name: str) -> str:
    """``emulator``, ``shared``, ``driver`` or ``other`` for a module of the drivers package."""
    if name == EMULATION or name.startswith(EMULATION + "."):
        return "emulator"
    for tier, shared in SHARED.items():
        if name == tier:
            return "other"
        if name.startswith(tier + ".emulator"):
            return "emulator"
        if name.startswith(tier + "."):
            return "shared" if name.removeprefix(tier + ".").split(".")[0] in shared else "driver"
    return "other"


def tier_of(name: str) -> str | None:
    return next((tier for tier in SHARED if name.startswith(tier + ".")), None)


def violations(name: str, imported: set[str]) -> list[str]:
    """What ``name`` must not import among ``imported`` (empty when the direction holds)."""
    mine, tier = side(name), tier_of(name)
    bad = []
    for target in sorted(imported):
        theirs = side(target)
        if name.startswith("conductor_algorithms") or name.startswith("conductor."):
            if target.startswith("conductor_drivers"):
                bad.append(f"{target} (algorithms and the core import no driver)")
        elif mine in ("driver", "shared") or name.startswith("conductor_drivers.sim"):
            if theirs == "emulator":
                bad.append(f"{target} (driver-side code imports no emulator code)")
            elif mine == "shared" and theirs == "driver":
                bad.append(f"{target} (a shared module imports only shared modules)")
        elif mine == "emulator":
            if name.startswith(EMULATION) and tier_of(target):
                bad.append(f"{target} (shared emulator code imports no tier)")
            elif theirs == "driver":
                bad.append(f"{target} (an emulator imports only the tier's codecs and tables)")
            elif theirs == "emulator" and tier_of(target) not in (None, tier):
                bad.append(f"{target} (one tier's emulator does not import another's)")
            elif target.startswith("conductor_drivers.sim.") and target not in WORLDS:
                bad.append(f"{target} (an emulator uses the physics worlds, not the simulator drivers)")
    return bad


@pytest.mark.parametrize("name", sorted(n for n in MODULES if not n.startswith("conductor_platforms")))
def test_module_imports_respect_the_dependency_direction(name):
    assert not violations(name, imports_of(name, MODULES[name])), violations(name, imports_of(name, MODULES[name]))


def test_the_checker_sees_a_violation_in_each_direction():
    assert violations("conductor_drivers.dynamixel.driver", {"conductor_drivers.dynamixel.emulator.chain"})
    assert violations("conductor_drivers.hubo_can.emulator.boards", {"conductor_drivers.hubo_can.poll"})
    assert violations("conductor_drivers.dynamixel.models", {"conductor_drivers.dynamixel.bus"})
    assert violations("conductor_drivers.emulation.backend", {"conductor_drivers.hubo_can.codec"})
    assert violations("conductor_drivers.dynamixel.emulator.chain", {"conductor_drivers.hubo_can.emulator.boards"})
    assert violations("conductor_drivers.hubo_can.emulator.physics_setup", {"conductor_drivers.sim.mujoco_driver"})
    assert violations("conductor_algorithms.walking", {"conductor_drivers.sim.world"})
    assert not violations("conductor_drivers.hubo_can.emulator.device", {"conductor_drivers.hubo_can.codec"})
    chain = "conductor_drivers.dynamixel.emulator.chain"
    relative = imports_of(chain, MODULES[chain])  # ``from ..packets`` and ``from .device`` resolve
    assert {"conductor_drivers.dynamixel.packets", "conductor_drivers.dynamixel.emulator.device"} <= relative


def test_every_folder_says_what_it_holds():
    for name, path in MODULES.items():
        if path.name == "__init__.py" and name.split(".")[0] in ("conductor_drivers", "conductor_algorithms"):
            doc = ast.get_docstring(ast.parse(path.read_text())) or ""
            assert len(doc) > 80 and "TODO" not in doc, f"{path}: the package docstring should say what it holds"
            for ref in {w.strip("`:.,()") for w in doc.split() if w.startswith(":mod:`.")}:
                target = ref.removeprefix("mod:`.").split("`")[0]
                assert f"{name}.{target}" in MODULES, f"{path}: :mod:`.{target}` does not exist"
