"""Per-robot calibration: servo zero trims on top of the platform's servo table.

Two robots built from one drawing differ by a few servo units where each horn
was mounted. A calibration YAML file names the robot's platform and variant
and, per joint, the trim in raw servo units added to the table's zero offset::

    platform: mini_hubo
    variant: rx28
    zero_trim:
      LHP: 3
      RKN: -2

The emulator accepts the same file to emulate that robot, so a driver run
without the file reads the trims back as joint offsets.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from conductor.errors import ConfigError
from conductor.typed import from_data


@dataclass
class Calibration:
    """One robot's calibration.

    Attributes:
        platform: platform name the file is for.
        variant: servo table variant (``None``: the platform's default).
        zero_trim: joint → raw servo units added to the table's zero offset.
    """

    platform: str
    variant: str | None = None
    zero_trim: dict[str, int] = field(default_factory=dict)


def load_calibration(path: str | Path) -> Calibration:
    """Read and check a calibration file; ``ConfigError`` names the file and field."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read calibration ({exc})") from None
    try:
        calibration = from_data(Calibration, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    for joint, trim in calibration.zero_trim.items():
        if isinstance(trim, bool) or not isinstance(trim, int):
            raise ConfigError(f"{path}: zero_trim.{joint}: expected an integer (servo units), got {trim!r}")
    return calibration
