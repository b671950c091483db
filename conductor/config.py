"""Run configuration: one YAML file per platform-and-driver choice.

Switching tier means switching config file and nothing else: the walking script
and its parameters are the same everywhere. :func:`load_config` reads a file
(a path, or the name of a shipped config: ``mini_hubo_mujoco``), applies
``--set key=value`` overrides and validates the result; every error names the
file and the dotted field (and the line, for YAML errors).

Rejected outright: a file that is not UTF-8 text, a duplicate key in any mapping
(YAML would silently keep the last one), and an empty file — an empty config
would run ``mini_hubo`` on ``mujoco`` with every default, which is never what an
empty or truncated file meant. Write the fields you mean; unset fields take the
defaults documented below.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from conductor import shipped
from conductor.camera import CameraConfig
from conductor.errors import ConfigError
from conductor.streaming import StreamConfig
from conductor.typed import from_data
from conductor.world import World


@dataclass
class DriverConfig:
    """Which driver runs the robot.

    Attributes:
        name: registered driver name (``conductor drivers`` lists them).
        options: driver-specific options, validated by the driver's ``Options``.
    """

    name: str = "mujoco"
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class LoopConfig:
    """The fixed-rate control loop.

    Attributes:
        rate: control rate [Hz]; ``None`` uses the platform's default.
        clock: ``wall`` paces ticks in real time; ``lockstep`` runs simulated time
            as fast as possible.
        max_duration: hard stop for the run [s], whatever the script says.
    """

    rate: float | None = field(default=None, metadata={"min": 1.0, "max": 10000.0})
    clock: Literal["wall", "lockstep"] = "lockstep"
    max_duration: float = field(default=600.0, metadata={"min": 0.0, "max": 86400.0})


@dataclass
class SafetyConfig:
    """Checks applied before every driver write.

    Attributes:
        ramp_time: start-up ramp from the measured pose to the first reference [s].
        velocity_scale: fraction of each joint's velocity limit allowed.
        max_tilt_deg: trunk tilt that counts as a fall [deg].
        min_base_height_ratio: base height below this fraction of the home height
            counts as a fall (only where the driver measures base height).
        safe_mode: what e-stop does: ``hold`` the pose or ``torque_off``.
    """

    ramp_time: float = field(default=1.0, metadata={"min": 0.0, "max": 60.0})
    velocity_scale: float = field(default=1.0, metadata={"min": 0.01, "max": 1.0})
    max_tilt_deg: float = field(default=40.0, metadata={"min": 1.0, "max": 90.0})
    min_base_height_ratio: float = field(default=0.6, metadata={"min": 0.0, "max": 1.0})
    safe_mode: Literal["hold", "torque_off"] = "hold"


@dataclass
class RecordConfig:
    """What a run writes to its output directory.

    Attributes:
        parquet: write every tick's state variables to ``log/`` (Parquet parts).
        rerun: write ``run.rrd``.
        flush_period: seconds of run time between flushes to disk [s].
        include: glob patterns of variables logged to rerun (Parquet keeps all).
        robot: with ``rerun``, also the 3D robot posed every tick, CoM, ZMP, forces and
            support polygon (``conductor/robot_view.py``).
    """

    parquet: bool = True
    rerun: bool = True
    flush_period: float = field(default=0.5, metadata={"min": 0.01, "max": 60.0})
    include: list[str] = field(default_factory=lambda: ["*"])
    robot: bool = True


@dataclass
class RunConfig:
    """A whole run: platform, driver, loop, safety, recording, world and script parameters.

    Attributes:
        platform: registered platform name.
        driver: the driver and its options.
        loop: loop rate and clock.
        safety: limits and fall detection.
        record: outputs.
        world: terrain (simulators build it, planners read it).
        stream: live state streaming over Zenoh (off by default).
        camera: camera frame rate and recording (cameras run only when something reads them).
        script: parameters of the script, validated by the script.
    """

    platform: str = "mini_hubo"
    driver: DriverConfig = field(default_factory=DriverConfig)
    loop: LoopConfig = field(default_factory=LoopConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    record: RecordConfig = field(default_factory=RecordConfig)
    world: World = field(default_factory=World)
    stream: StreamConfig = field(default_factory=StreamConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    script: dict[str, Any] = field(default_factory=dict)


class UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, rejecting a key repeated in one mapping (naming it and both lines)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        """Build a mapping; raise :class:`ConfigError` on a duplicate key."""
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            line = key_node.start_mark.line + 1
            try:
                first = seen.setdefault(key, line)
            except TypeError:  # an unhashable key: the base class reports it
                continue
            if first != line:
                raise ConfigError(f"line {line}: duplicate key {key!r} (first given at line {first})")
        return super().construct_mapping(node, deep)


def parse_yaml(text: str) -> Any:
    """Parse YAML with :class:`UniqueKeyLoader` (no tags that run code, no duplicate keys)."""
    return yaml.load(text, Loader=UniqueKeyLoader)  # safe: UniqueKeyLoader is a SafeLoader


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``"loop.rate=500"`` into (``["loop", "rate"]``, ``500``); values parse as YAML."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {text!r}: expected key=value")
    try:
        value = parse_yaml(raw) if raw.strip() else ""
    except (yaml.YAMLError, ConfigError) as exc:
        raise ConfigError(f"--set {text!r}: value is not valid YAML ({exc})") from None
    return key.strip().split("."), value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``key.sub=value`` overrides to raw config data, creating mappings as needed."""
    for text in overrides:
        keys, value = parse_override(text)
        node = data
        for k in keys[:-1]:
            child = node.setdefault(k, {})
            if not isinstance(child, dict):
                raise ConfigError(f"--set {text!r}: {k} is not a mapping")
            node = child
        node[keys[-1]] = value
    return data


def read_config_data(path: Path) -> dict[str, Any]:
    """The mapping in config file ``path``.

    Raises:
        ConfigError: ``"<file>: <problem>"``: missing, a directory, unreadable, not
            UTF-8, not YAML, a duplicate key, empty, or not a mapping.
    """
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(shipped.not_found("config", path)) from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a config file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        byte = exc.object[exc.start]
        raise ConfigError(f"{path}: not UTF-8 text (byte 0x{byte:02x} at offset {exc.start})") from None
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    if data is None:
        raise ConfigError(f"{path}: the config is empty; give at least platform and driver "
                          "(configs/*.yaml are examples; unset fields take their defaults)")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    return data


def load_config(path: str | Path, overrides: list[str] = ()) -> RunConfig:
    """Read, override and validate a run config (a path, or the name of a shipped config).

    Raises:
        ConfigError: ``"<file>: <field>: <problem>"``.
    """
    path = shipped.find("config", path)
    data = read_config_data(path)
    try:
        return from_data(RunConfig, apply_overrides(data, list(overrides)))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
