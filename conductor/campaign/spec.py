"""The campaign spec: one YAML file naming a base run, what to sweep and what counts as success.

Example (``configs/campaigns/kp_stride.yaml``)::

    config: ../mini_hubo_mujoco.yaml     # paths are relative to the spec file
    script: ../../scripts/walk.py
    set: [script.steps=6]                # base overrides, as conductor run --set
    grid:                                # every combination
      driver.options.kp_scale: [0.5, 1.0, 2.0]
      script.stride: [0.03, 0.05]
    random:                              # `draws` seeded draws, shared by every grid point
      script.turn: {uniform: [-5, 5]}
    draws: 2
    seeds: 1                             # trials per (grid point, draw), each with its own seed
    success:
      - {figure: script.fell, equals: false}
    plot: {x: script.stride, lines: [driver.options.kp_scale]}

:func:`load_spec` validates it with :mod:`conductor.typed`; every error names the
spec file and the field (``"kp.yaml: grid.script.stride: expected a list of values"``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from conductor.campaign.paths import parse_assignment, parse_path
from conductor.errors import ConfigError
from conductor.typed import from_data

#: The largest trial seed: seeds fit the config fields that take one (``0 .. 2**31 - 1``).
MAX_SEED = 2**31 - 1


@dataclass
class Distribution:
    """The law of one random parameter; exactly one field is given.

    Attributes:
        uniform: ``[low, high]``, uniform on the interval.
        normal: ``[mean, std]``, Gaussian.
        integers: ``[low, high]``, uniform on the integers, both ends included.
        choice: values, one drawn with equal probability.
        decimals: round drawn numbers to this many decimals (readable tables).
    """

    uniform: list[float] | None = None
    normal: list[float] | None = None
    integers: list[int] | None = None
    choice: list[Any] | None = None
    decimals: int | None = field(default=None, metadata={"min": 0, "max": 12})

    def __post_init__(self) -> None:
        given = [n for n in ("uniform", "normal", "integers", "choice") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of uniform, normal, integers, choice (got {given or 'none'})")
        values = getattr(self, given[0])
        if given[0] != "choice" and len(values) != 2:
            raise ValueError(f"{given[0]}: expected two numbers, got {values}")
        if given[0] == "choice" and not values:
            raise ValueError("choice: expected at least one value")
        if given[0] in ("uniform", "integers") and values[0] > values[1]:
            raise ValueError(f"{given[0]}: low {values[0]} is above high {values[1]}")
        if given[0] == "normal" and values[1] < 0:
            raise ValueError(f"normal: std {values[1]} is negative")

    @property
    def kind(self) -> str:
        """The given law's name."""
        return next(n for n in ("uniform", "normal", "integers", "choice") if getattr(self, n) is not None)


@dataclass
class Requirement:
    """One condition on a trial's summary figure for the trial to succeed.

    Attributes:
        figure: dotted key of the flattened summary (``script.fell``, ``script.zmp_inside_pct``).
        equals: the figure must equal this value.
        min: the figure must be at least this.
        max: the figure must be at most this.
    """

    figure: str
    equals: Any = None
    min: float | None = None
    max: float | None = None

    def __post_init__(self) -> None:
        if self.equals is None and self.min is None and self.max is None:
            raise ValueError(f"{self.figure}: give equals, min or max")


@dataclass
class PlotSpec:
    """The headline plot and console table.

    Attributes:
        x: swept parameter on the x axis; empty: the first grid path (else the first random one).
        lines: parameters whose combinations get one line each (e.g. a controller on/off).
        y: ``success`` (success rate [%]) or a flattened summary figure (its mean over trials).
    """

    x: str = ""
    lines: list[str] = field(default_factory=list)
    y: str = "success"


@dataclass
class CampaignSpec:
    """A campaign: a base run and what varies between its trials.

    Attributes:
        config: base run config, relative to the spec file.
        script: script file, relative to the spec file.
        name: campaign name; empty: the spec file's stem.
        set: base overrides (``KEY=VALUE`` as ``conductor run --set``, list indices allowed).
        grid: path → values; the trials cover every combination.
        random: path → :class:`Distribution`; ``draws`` draws from the campaign seed.
        draws: random draws, each run at every grid point (paired comparisons).
        seeds: trials per grid point and draw, each with its own seed.
        seed: the campaign seed; the draws and every trial's seed derive from it.
        seed_paths: config paths that receive the trial's seed (e.g. ``world.random_pushes.seed``).
        record: write a rerun ``.rrd`` per trial (the Parquet log is always written: figures need it).
        timeout_s: a trial still running after this long is stopped and recorded as ``timeout`` [s].
        success: conditions on the figures, besides the outcome ``completed``.
        plot: the headline plot and console table.
    """

    config: str
    script: str
    name: str = ""
    set: list[str] = field(default_factory=list)
    grid: dict[str, Any] = field(default_factory=dict)
    random: dict[str, Any] = field(default_factory=dict)
    draws: int = field(default=1, metadata={"min": 1, "max": 1_000_000})
    seeds: int = field(default=1, metadata={"min": 1, "max": 1_000_000})
    seed: int = field(default=0, metadata={"min": 0, "max": MAX_SEED})
    seed_paths: list[str] = field(default_factory=list)
    record: bool = False
    timeout_s: float = field(default=600.0, metadata={"min": 1.0, "max": 86400.0})
    success: list[Requirement] = field(default_factory=list)
    plot: PlotSpec = field(default_factory=PlotSpec)


@dataclass
class LoadedSpec:
    """A validated spec with its resolved paths.

    Attributes:
        spec: the typed spec.
        path: the spec file.
        config_path: the base config, absolute.
        script_path: the script, absolute.
        base: base overrides as (path, value).
        grid: grid paths and their values, in file order.
        random: random paths and their laws, in file order.
    """

    spec: CampaignSpec
    path: Path
    config_path: Path
    script_path: Path
    base: list[tuple[str, Any]]
    grid: dict[str, list[Any]]
    random: dict[str, Distribution]

    @property
    def name(self) -> str:
        """The campaign's name."""
        return self.spec.name or self.path.stem

    @property
    def swept(self) -> list[str]:
        """Every swept path, grid first."""
        return [*self.grid, *self.random]


def load_spec(path: str | Path) -> LoadedSpec:
    """Read and validate a campaign spec.

    Raises:
        ConfigError: ``"<spec file>: <field>: <problem>"``.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: campaign spec not found") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    try:
        return _validate(path, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def _validate(path: Path, data: Any) -> LoadedSpec:
    if not isinstance(data, dict):
        raise ConfigError("<root>: expected a mapping")
    spec = from_data(CampaignSpec, data)
    here = path.resolve().parent
    config_path, script_path = here / spec.config, here / spec.script
    if not config_path.is_file():
        raise ConfigError(f"config: {config_path} not found")
    if not script_path.is_file():
        raise ConfigError(f"script: {script_path} not found")
    base = []
    for i, text in enumerate(spec.set):
        try:
            base.append(parse_assignment(text))
        except ConfigError as exc:
            raise ConfigError(f"set[{i}]: {exc}") from None
    grid = {}
    for key, values in spec.grid.items():
        _check_path(f"grid.{key}", key)
        if not isinstance(values, list) or not values:
            raise ConfigError(f"grid.{key}: expected a non-empty list of values, got {values!r}")
        grid[key] = values
    laws = {}
    for key, law in spec.random.items():
        _check_path(f"random.{key}", key)
        if key in grid:
            raise ConfigError(f"random.{key}: also swept by grid.{key}")
        laws[key] = from_data(Distribution, law, f"random.{key}")
    if spec.draws > 1 and not laws:
        raise ConfigError(f"draws: {spec.draws} draws, but nothing is random (add a random: section)")
    for i, key in enumerate(spec.seed_paths):
        _check_path(f"seed_paths[{i}]", key)
    swept = [*grid, *laws]
    for name, key in [("plot.x", spec.plot.x)] + [(f"plot.lines[{i}]", k) for i, k in enumerate(spec.plot.lines)]:
        if key and key not in swept:
            raise ConfigError(f"{name}: {key!r} is not swept (swept: {', '.join(swept) or 'nothing'})")
    return LoadedSpec(spec, path, config_path, script_path, base, grid, laws)


def _check_path(field_name: str, key: str) -> None:
    try:
        parse_path(key)
    except ConfigError as exc:
        raise ConfigError(f"{field_name}: {exc}") from None
