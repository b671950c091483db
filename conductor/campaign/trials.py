"""From a spec to its trials: every grid point × draw × seed, each with a resolved run config.

A trial is an ordinary ``conductor run`` of the spec's script on one config: the base
config file, the spec's ``set`` overrides, then the trial's parameters and seed,
applied to the raw data in that order. Everything a trial's result depends on
that Conductor can see — that resolved config, the script file's bytes, the seed
and the timeout — goes into its :attr:`Trial.digest`, and its id is the digest's
head, so a changed spec cannot be mistaken for a finished trial (:mod:`.store`).

Seeds: draw ``k`` of the random parameters comes from ``numpy.random.default_rng([seed, k])``,
the same at every grid point (a controller and its absence meet the same pushes);
a trial's seed hashes the campaign seed, its parameters, its draw and replicate.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from conductor import registry
from conductor.campaign.paths import set_path
from conductor.campaign.spec import MAX_SEED, Distribution, LoadedSpec
from conductor.config import RunConfig
from conductor.errors import ConductorError, ConfigError
from conductor.typed import from_data


@dataclass(frozen=True)
class Trial:
    """One run of the campaign.

    Attributes:
        index: position in the campaign's order (grid point, then draw, then replicate).
        params: swept path → value.
        draw: random draw number.
        replicate: seed number within the grid point and draw.
        seed: the trial's seed (``0 .. 2**31 - 1``), written to the spec's ``seed_paths``.
        config: the resolved raw run config.
        digest: sha256 of everything the result depends on (hex).
    """

    index: int
    params: dict[str, Any]
    draw: int
    replicate: int
    seed: int
    config: dict[str, Any]
    digest: str

    @property
    def id(self) -> str:
        """Short stable name: the digest's first 12 hex digits (the trial's directory name)."""
        return self.digest[:12]

    def label(self) -> str:
        """``"script.stride=0.05, seed 123"``, for messages."""
        return ", ".join([*(f"{k}={v}" for k, v in self.params.items()), f"seed {self.seed}"])


def canonical(obj: Any) -> str:
    """JSON with sorted keys and no spaces: equal data, equal text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)


def trial_seed(campaign_seed: int, params: dict[str, Any], draw: int, replicate: int) -> int:
    """The trial's seed from the campaign seed and what identifies the trial."""
    text = canonical([campaign_seed, params, draw, replicate])
    return int(hashlib.sha256(text.encode()).hexdigest()[:16], 16) % (MAX_SEED + 1)


def draw_values(laws: dict[str, Distribution], campaign_seed: int, k: int) -> dict[str, Any]:
    """Draw ``k`` of every random parameter, in the spec's order."""
    rng = np.random.default_rng([campaign_seed, k])
    out = {}
    for path, law in laws.items():
        if law.kind == "uniform":
            value = float(rng.uniform(*law.uniform))
        elif law.kind == "normal":
            value = float(rng.normal(*law.normal))
        elif law.kind == "integers":
            value = int(rng.integers(law.integers[0], law.integers[1], endpoint=True))
        else:
            value = law.choice[int(rng.integers(len(law.choice)))]
        if law.decimals is not None and isinstance(value, float):
            value = round(value, law.decimals)
        out[path] = value
    return out


def expand(loaded: LoadedSpec) -> list[Trial]:
    """Every trial of the spec, each config validated (no device is touched).

    Raises:
        ConfigError: naming the spec file, the field and the trial's values.
    """
    try:
        return _expand(loaded)
    except ConfigError as exc:
        raise ConfigError(f"{loaded.path}: {exc}") from None


def _expand(loaded: LoadedSpec) -> list[Trial]:
    spec = loaded.spec
    base = _base_config(loaded)
    script_hash = hashlib.sha256(loaded.script_path.read_bytes()).hexdigest()
    draws = [draw_values(loaded.random, spec.seed, k) for k in range(spec.draws)]
    checked: set[str] = set()
    trials = []
    for point in itertools.product(*loaded.grid.values()):
        for k, drawn in enumerate(draws):
            params = {**dict(zip(loaded.grid, point)), **drawn}
            for r in range(spec.seeds):
                seed = trial_seed(spec.seed, params, k, r)
                config = copy.deepcopy(base)
                for path, value in params.items():
                    _set(config, path, value, _origin(loaded, path))
                for i, path in enumerate(spec.seed_paths):
                    _set(config, path, seed, f"seed_paths[{i}]")
                _check(config, params, checked)
                digest = hashlib.sha256(canonical({"config": config, "script": script_hash, "seed": seed,
                                                   "timeout_s": spec.timeout_s}).encode()).hexdigest()
                trials.append(Trial(len(trials), params, k, r, seed, config, digest))
    return trials


def _base_config(loaded: LoadedSpec) -> dict[str, Any]:
    try:
        data = yaml.safe_load(loaded.config_path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"config: {loaded.config_path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config: {loaded.config_path}: top level must be a mapping")
    for i, (path, value) in enumerate(loaded.base):
        _set(data, path, value, f"set[{i}]")
    set_path(data, "record.rerun", loaded.spec.record)
    set_path(data, "record.parquet", True)
    return data


def _origin(loaded: LoadedSpec, path: str) -> str:
    return f"grid.{path}" if path in loaded.grid else f"random.{path}"


def _set(config: dict[str, Any], path: str, value: Any, origin: str) -> None:
    try:
        set_path(config, path, value)
    except ConfigError as exc:
        raise ConfigError(f"{origin}: {exc}") from None


def _check(config: dict[str, Any], params: dict[str, Any], checked: set[str]) -> None:
    """Validate a trial's config as ``conductor check`` does, once per distinct config."""
    key = canonical(config)
    if key in checked:
        return
    checked.add(key)
    where = ", ".join(f"{k}={v!r}" for k, v in params.items()) or "the base run"
    try:
        run = from_data(RunConfig, copy.deepcopy(config))
        if run.platform not in registry.available("platform"):
            raise ConfigError(f"platform: unknown platform {run.platform!r} "
                              f"(known: {', '.join(sorted(registry.available('platform')))})")
        driver = registry.load("driver", run.driver.name)
        from_data(driver.Options, run.driver.options, "driver.options")
    except ConductorError as exc:
        raise ConfigError(f"trial with {where}: {exc}") from None
