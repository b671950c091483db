"""Scripts: the user's program, one Python file run by ``conductor run CONFIG SCRIPT``.

A script defines ``build(ctx: ScriptContext)``, which validates its parameters
and adds algorithms; the runtime then runs them at the loop rate until
``ctx.duration`` elapses or every algorithm reports ``done()``. Optionally:

- ``summarize(log, ctx) -> dict``: figures computed from the recorded log (a
  pandas DataFrame) that go into ``summary.json`` under ``"script"``;
- ``blueprint(ctx)``: a rerun blueprint sent with the recording.

The same script runs unchanged on every tier: it sees only the platform, the
world and named state variables, never the driver.

A script that cannot be loaded or built is bad input (exit 2), named by
:func:`load_script` and :func:`build_script`: a syntax error as ``file:line``,
an exception with its type, message and the line that raised it, and a
``SystemExit`` as what it is — a script must raise an error, not exit, or the
run would end having written nothing.
"""

from __future__ import annotations

import importlib.util
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar

from conductor import registry, shipped
from conductor.algorithm import Algorithm
from conductor.config import RunConfig
from conductor.errors import ConductorError, ConfigError, PluginError
from conductor.platform import Platform
from conductor.stopping import StopRequest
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
        stop: the run's stop request (signals, ``conductor estop``); an algorithm that may
            end the run, such as an operator's e-stop over the teleop link, calls its
            :meth:`~conductor.stopping.StopRequest.request`.
    """

    platform: Platform
    config: RunConfig
    period: float
    config_name: str = "<config>"
    algorithms: list[Algorithm] = field(default_factory=list)
    duration: float | None = None
    points2d: dict[str, tuple[str, str]] = field(default_factory=dict)
    static: list[tuple[str, Any]] = field(default_factory=list)
    stop: StopRequest = field(default_factory=StopRequest)

    def params(self, cls: type[P]) -> P:
        """The config's ``script:`` section validated as dataclass ``cls``.

        Raises:
            ConfigError: naming the config file and ``script.<field>``.
        """
        try:
            return from_data(cls, self.config.script, "script")
        except ConfigError as exc:
            raise ConfigError(f"{self.config_name}: {exc}") from None

    def expected_duration(self) -> float | None:
        """How long the run should take [s]: :attr:`duration`, else the longest finite algorithm's task."""
        if self.duration is not None:
            return self.duration
        known = [d for a in self.algorithms if a.finite and (d := a.expected_duration()) is not None]
        return max(known, default=None)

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


def script_error(path: str | Path, step: str, exc: BaseException) -> ConfigError:
    """The bad-input error for ``exc`` raised by script ``path`` during ``step`` (``loading``, ``build()``)."""
    if isinstance(exc, SyntaxError):
        return ConfigError(f"{exc.filename or path}:{exc.lineno}: syntax error: {exc.msg}")
    if isinstance(exc, SystemExit):
        return ConfigError(f"{path}: {step} called SystemExit({exc.code!r}); "
                           "a script must raise an error naming the problem, not exit")
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {frames[-1].filename}:{frames[-1].lineno})" if frames else ""
    return ConfigError(f"{path}: {step} raised {type(exc).__name__}: {exc}{where}")


def load_script(path: str | Path) -> ModuleType:
    """Import a script file (a path, or the name of a shipped script) as a module; it must define ``build``.

    Raises:
        ConfigError: not found, a syntax error (``file:line``), an exception or
            ``SystemExit`` while importing (:func:`script_error`), or no ``build``.
    """
    path = shipped.find("script", path)
    if not path.is_file():
        raise ConfigError(shipped.not_found("script", path))
    name = f"conductor_script_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException as exc:
        sys.modules.pop(name, None)
        if isinstance(exc, (ConductorError, KeyboardInterrupt)):
            raise
        raise script_error(path, "loading the script", exc) from None
    if not callable(getattr(module, "build", None)):
        raise ConfigError(f"{path}: a script must define build(ctx)")
    return module


def build_script(module: ModuleType, ctx: ScriptContext) -> None:
    """Call the script's ``build(ctx)``; what it raises becomes a :class:`ConfigError` naming the script.

    Conductor's own errors (a bad ``script.<field>``, an unknown algorithm) pass
    through unchanged: they already name what was wrong.
    """
    try:
        module.build(ctx)
    except (ConductorError, KeyboardInterrupt):
        raise
    except BaseException as exc:
        raise script_error(module.__file__, "build()", exc) from None
