"""Scripts: the user's program, one Python file run by ``conductor run CONFIG SCRIPT``.

A script defines ``build(ctx: ScriptContext)``, which validates its parameters
and adds algorithms; the runtime then runs them at the loop rate until
``ctx.duration`` elapses or every algorithm reports ``done()``. Optionally:

- ``summarize(log, ctx) -> dict``: figures computed from the recorded log (a
  pandas DataFrame) that go into ``summary.json`` under ``"script"``;
- ``blueprint(ctx)``: a rerun blueprint sent with the recording.

The same script runs unchanged on every tier: it sees only the platform, the
world and named state variables, never the driver.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar

from conductor import registry
from conductor.algorithm import Algorithm
from conductor.config import RunConfig
from conductor.errors import ConfigError, PluginError
from conductor.platform import Platform
from conductor.typed import from_data

P = TypeVar("P")


@dataclass
class ScriptContext:
    """What a script's ``build`` sees and fills in.

    Attributes:
        platform: the robot.
        config: the whole run config (``config.world`` for terrain).
        period: control period [s].
        config_name: config file path, for error messages.
        algorithms: algorithms added so far, run in this order every tick.
        duration: run length [s]; None runs until every algorithm is done.
        points2d: rerun entity -> (x variable, y variable), logged as a moving point
            (e.g. ``{"top/zmp": ("zmp.x", "zmp.y")}`` for a top view).
        static: (rerun entity, archetype) pairs logged once, timeless (footprints).
    """

    platform: Platform
    config: RunConfig
    period: float
    config_name: str = "<config>"
    algorithms: list[Algorithm] = field(default_factory=list)
    duration: float | None = None
    points2d: dict[str, tuple[str, str]] = field(default_factory=dict)
    static: list[tuple[str, Any]] = field(default_factory=list)

    def params(self, cls: type[P]) -> P:
        """The config's ``script:`` section validated as dataclass ``cls``.

        Raises:
            ConfigError: naming the config file and ``script.<field>``.
        """
        try:
            return from_data(cls, self.config.script, "script")
        except ConfigError as exc:
            raise ConfigError(f"{self.config_name}: {exc}") from None

    def add(self, algorithm: str | Algorithm, **options: Any) -> Algorithm:
        """Add an algorithm instance, or a registered one by name built with ``options``."""
        if isinstance(algorithm, str):
            cls = registry.load("algorithm", algorithm)
            try:
                algorithm = cls(self.platform, **options)
            except TypeError as exc:
                raise PluginError(f"algorithm {algorithm!r}: bad options {sorted(options)}: {exc}") from None
        self.algorithms.append(algorithm)
        return algorithm


def load_script(path: str | Path) -> ModuleType:
    """Import a script file as a module; it must define ``build``."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: script not found")
    name = f"conductor_script_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    if not callable(getattr(module, "build", None)):
        raise ConfigError(f"{path}: a script must define build(ctx)")
    return module
