"""Assembling a run: every plugin resolved and every option validated, no device touched.

:func:`assemble` is the first step of :func:`conductor.runtime.run` and all that
``conductor check`` does, so the two accept and reject the same input with the
same message. It resolves the platform and driver (naming the config file and
field when one is unknown or they do not fit together), validates the driver's
options, loads and builds the script (its parameters, its algorithms), sets up
the camera feed when an algorithm reads images (:mod:`conductor.camera`), builds
the schema and binds every algorithm to it, and checks the stream section as the
streamer will. It opens no device and no socket and writes nothing.

Stream endpoints are checked with :mod:`conductor.zenoh_config` (multicast scouting disabled, explicit
loopback TCP endpoints only) here, before any Zenoh session opens.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from conductor import registry
from conductor.camera import CameraFeed, camera_feed
from conductor.config import RunConfig
from conductor.driver import Driver, DriverContext
from conductor.errors import ConfigError, DriverError, PluginError
from conductor.loop import stage_names
from conductor.platform import Platform
from conductor.script import ScriptContext, build_script, load_script
from conductor.state import Schema
from conductor.streaming import check_key, select
from conductor.timing import timing_variables
from conductor.typed import from_data
from conductor.zenoh_config import check_endpoint, zenoh_config_data


@dataclass
class Assembly:
    """Everything a run needs, built and validated by :func:`assemble`; no device opened, nothing written.

    Attributes:
        config: the run config.
        config_name: its file, for messages.
        platform: the robot.
        period: control period [s].
        driver: constructed, not configured.
        ctx: the script context after ``build(ctx)``: algorithms, duration, views.
        script: the script module, None when assembled without one (``conductor check CONFIG``).
        script_path: its file, or None.
        schema: every state variable of the run, algorithms bound to it.
        stages: loop timing stages.
        blueprint: the script's rerun blueprint, or None.
        camera: the camera feed, None when nothing reads or records a camera.
    """

    config: RunConfig
    config_name: str
    platform: Platform
    period: float
    driver: Driver
    ctx: ScriptContext
    script: ModuleType | None
    script_path: Path | None
    schema: Schema
    stages: list[str]
    blueprint: Any = None
    camera: CameraFeed | None = None


def load_platform(name: str) -> Platform:
    """The registered platform ``name``."""
    platform = registry.load("platform", name)
    if not isinstance(platform, Platform):
        raise PluginError(f"platform {name!r} entry point does not give a conductor.platform.Platform")
    return platform


def build_driver(config: RunConfig, platform: Platform, period: float, config_name: str) -> Driver:
    """Resolve and construct the driver; options are validated, no device is opened.

    Raises:
        PluginError: unknown driver (naming the file and ``driver.name``).
        ConfigError: bad ``driver.options``, or a driver that cannot run this platform
            (naming the file, ``driver.name`` and ``platform``).
    """
    try:
        cls = registry.load("driver", config.driver.name)
    except PluginError as exc:
        raise PluginError(f"{config_name}: driver.name: {exc}") from None
    try:
        options = from_data(cls.Options, config.driver.options, "driver.options")
    except ConfigError as exc:
        raise ConfigError(f"{config_name}: {exc}") from None
    context = DriverContext(period=period, lockstep=config.loop.clock == "lockstep", world=config.world,
                            safe_mode=config.safety.safe_mode)
    try:
        return cls(platform, options, context)
    except (ConfigError, PluginError, DriverError) as exc:  # a constructor does no I/O: this is about the input
        raise ConfigError(f"{config_name}: driver.name {config.driver.name!r} with platform "
                          f"{platform.name!r}: {exc}") from None


def run_schema(platform: Platform, driver: Driver, algorithms: list, camera: CameraFeed | None = None) -> Schema:
    """The run's variables: the platform's, the driver's extras, algorithm outputs, ``camera.*`` and ``loop.*``."""
    extra = driver.extra_variables() + [v for a in algorithms for v in a.outputs()]
    extra += camera.variables() if camera is not None else []
    return Schema.for_platform(platform, extra + timing_variables(stage_names(algorithms)))


def check_stream(config: RunConfig, schema: Schema, config_name: str) -> None:
    """Validate ``stream:`` as :class:`StateStreamer` will, without opening a session.

    Endpoints must be loopback even while streaming is off, so that turning it on
    with ``--set stream.enabled=true`` cannot expose the robot.
    """
    stream = config.stream
    try:
        for kind, endpoints in (("listen", stream.listen), ("connect", stream.connect)):
            for i, endpoint in enumerate(endpoints):
                check_endpoint(endpoint, f"stream.{kind}[{i}]", kind == "listen")
        if stream.enabled:
            zenoh_config_data(stream.listen, stream.connect, "stream")
            check_key(stream.key.replace("{platform}", schema.platform_name), "stream.key")
            select(schema, stream.include)
    except ConfigError as exc:
        raise ConfigError(f"{config_name}: {exc}") from None


def assemble(*, config: RunConfig, script: str | Path | None, config_name: str = "<config>") -> Assembly:
    """Build and validate a run without touching a device (what ``conductor check`` runs).

    Raises:
        ConfigError, PluginError, StateError: bad input, naming the file and field,
            the plugin or the variable.
    """
    try:
        platform = load_platform(config.platform)
    except PluginError as exc:
        raise PluginError(f"{config_name}: platform: {exc}") from None
    period = 1.0 / (config.loop.rate or platform.control_rate)
    driver = build_driver(config, platform, period, config_name)
    ctx = ScriptContext(platform=platform, config=config, period=period, config_name=config_name)
    module = load_script(script) if script is not None else None
    if module is not None:
        build_script(module, ctx)  # the script validates its parameters and adds its algorithms
    camera = camera_feed(config.camera, platform, driver, ctx.algorithms, period, config_name)  # None: no camera
    schema = run_schema(platform, driver, ctx.algorithms, camera)
    for algorithm in ctx.algorithms:
        algorithm.bind(schema)  # a variable the platform lacks fails here, naming it
    if camera is not None:
        camera.bind(schema)
    schema.resolve(driver.provides())
    for x, y in ctx.points2d.values():
        schema.resolve([x, y])
    check_stream(config, schema, config_name)
    blueprint = module.blueprint(ctx) if module is not None and hasattr(module, "blueprint") else None
    return Assembly(config, config_name, platform, period, driver, ctx, module,
                    Path(module.__file__) if module is not None else None, schema,
                    stage_names(ctx.algorithms), blueprint, camera)
