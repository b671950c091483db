"""State variables: named, unit-carrying float64 scalars in one flat array.

Every quantity that crosses a module boundary is a state variable with a dotted
name (``joint.LHP.pos``, ``ft.lfoot.fz``, ``zmp.x``). A :class:`Schema` fixes the
names, units and order once per run; a :class:`State` holds one tick's values.
Groups declared together (all joint positions, one sensor's wrench) are
contiguous, so :meth:`State.view` hands out numpy views with no copying.

Naming (see ``docs/state-variables.md``):

- ``joint.<J>.ref`` reference written by algorithms [rad]
- ``joint.<J>.cmd`` command after the safety layer, sent by the driver [rad]
- ``joint.<J>.pos`` / ``.vel`` / ``.tau`` measured [rad, rad/s, N·m]
- ``ft.<S>.fx|fy|fz`` [N] and ``ft.<S>.mx|my|mz`` [N·m]: ground-reaction wrench
  on the foot (fz > 0 when standing), at the sensor origin, in the foot frame
- ``imu.<S>.qw|qx|qy|qz`` orientation, ``.wx|wy|wz`` [rad/s], ``.ax|ay|az`` [m/s²]
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from conductor.errors import StateError
from conductor.platform import Platform


@dataclass(frozen=True)
class Variable:
    """Declaration of one scalar state variable.

    Attributes:
        name: dotted name, e.g. ``"joint.LHP.pos"``.
        unit: SI unit symbol, ``"1"`` for dimensionless.
        description: short human text.
    """

    name: str
    unit: str
    description: str = ""


#: (field, unit, description) of every joint's variables; ``{}`` is the joint name.
JOINT_FIELDS = (
    ("ref", "rad", "reference of joint {} written by the algorithms"),
    ("cmd", "rad", "command to joint {} after the safety layer, sent by the driver"),
    ("pos", "rad", "measured position of joint {}"),
    ("vel", "rad/s", "measured velocity of joint {}"),
    ("tau", "N*m", "estimated actuator torque of joint {}"),
)
#: (field, unit, description) of a force/torque sensor's variables; ``{}`` is the sensor name.
FT_FIELDS = tuple(
    (f"f{a}", "N", f"ground-reaction force along {a} on sensor {{}}, at its origin, foot frame") for a in "xyz"
) + tuple((f"m{a}", "N*m", f"ground-reaction moment about {a} at the origin of sensor {{}}, foot frame") for a in "xyz")
#: (field, unit, description) of an IMU's variables; ``{}`` is the sensor name.
IMU_FIELDS = (
    *((f"q{a}", "1", f"orientation quaternion {a} of IMU {{}} in the world") for a in "wxyz"),
    *((f"w{a}", "rad/s", f"angular rate about {a} of IMU {{}}, body frame") for a in "xyz"),
    *((f"a{a}", "m/s^2", f"proper acceleration along {a} of IMU {{}}, body frame") for a in "xyz"),
)
DERIVED = (
    Variable("zmp.x", "m", "ZMP from ankle F/T, world frame"),
    Variable("zmp.y", "m", "ZMP from ankle F/T, world frame"),
    Variable("com.x", "m", "center of mass, world frame"),
    Variable("com.y", "m", "center of mass, world frame"),
    Variable("com.z", "m", "center of mass, world frame"),
    Variable("time", "s", "run time at the start of the tick"),
)


def platform_variables(platform: Platform) -> list[Variable]:
    """All variables a platform owns: joints field-major, then sensors, then derived."""
    out: list[Variable] = []
    for field_name, unit, text in JOINT_FIELDS:
        out += [Variable(f"joint.{j.name}.{field_name}", unit, text.format(j.name)) for j in platform.joints]
    for sensor in platform.sensors_of("ft"):
        out += [Variable(f"ft.{sensor.name}.{f}", u, text.format(sensor.name)) for f, u, text in FT_FIELDS]
    for sensor in platform.sensors_of("imu"):
        out += [Variable(f"imu.{sensor.name}.{f}", u, text.format(sensor.name)) for f, u, text in IMU_FIELDS]
    return out + list(DERIVED)


class Schema:
    """An ordered, immutable set of variables with name lookup."""

    def __init__(self, platform_name: str, variables: Iterable[Variable]):
        self.platform_name = platform_name
        self.variables: tuple[Variable, ...] = tuple(variables)
        self._index: dict[str, int] = {}
        for i, var in enumerate(self.variables):
            if var.name in self._index:
                raise StateError(f"variable {var.name!r} declared twice on {platform_name}")
            self._index[var.name] = i

    @classmethod
    def for_platform(cls, platform: Platform, extra: Iterable[Variable] = ()) -> Schema:
        """The platform's variables followed by ``extra`` (driver and algorithm outputs)."""
        extra = [v for v in extra if v.name not in {p.name for p in platform_variables(platform)}]
        unique = list({v.name: v for v in extra}.values())
        return cls(platform.name, platform_variables(platform) + unique)

    @property
    def names(self) -> list[str]:
        """Variable names in order."""
        return [v.name for v in self.variables]

    def __len__(self) -> int:
        return len(self.variables)

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def index(self, name: str) -> int:
        """Position of ``name``; raises :class:`StateError` naming the platform."""
        try:
            return self._index[name]
        except KeyError:
            raise StateError(f"platform {self.platform_name} has no state variable {name!r}") from None

    def resolve(self, patterns: Sequence[str]) -> np.ndarray:
        """Indices of names or glob patterns (``joint.*.pos``), in schema order per pattern.

        Raises:
            StateError: a name or a pattern matches nothing; the message names it.
        """
        out: list[int] = []
        for pattern in patterns:
            if any(c in pattern for c in "*?["):
                hits = [i for i, v in enumerate(self.variables) if fnmatch.fnmatchcase(v.name, pattern)]
                if not hits:
                    raise StateError(f"platform {self.platform_name} has no state variable matching {pattern!r}")
                out += hits
            else:
                out.append(self.index(pattern))
        return np.asarray(out, dtype=np.intp)

    def unit(self, name: str) -> str:
        """Unit of ``name``."""
        return self.variables[self.index(name)].unit


class State:
    """One tick's values for a :class:`Schema`; unset values are NaN."""

    def __init__(self, schema: Schema):
        self.schema = schema
        self.values = np.full(len(schema), np.nan)
        self._views: dict[str, np.ndarray | slice] = {}

    def __getitem__(self, name: str) -> float:
        return float(self.values[self.schema.index(name)])

    def __setitem__(self, name: str, value: float) -> None:
        self.values[self.schema.index(name)] = value

    def view(self, pattern: str) -> np.ndarray:
        """Values matching ``pattern``: a writable view if contiguous, else a copy.

        Use :meth:`assign` to write through a non-contiguous selection.
        """
        key = self._views.get(pattern)
        if key is None:
            idx = self.schema.resolve([pattern])
            contiguous = len(idx) > 0 and np.all(np.diff(idx) == 1)
            key = slice(int(idx[0]), int(idx[-1]) + 1) if contiguous else idx
            self._views[pattern] = key
        return self.values[key]

    def assign(self, pattern: str, values: np.ndarray | Sequence[float]) -> None:
        """Write ``values`` to the variables matching ``pattern``."""
        self.view(pattern)  # resolves and caches the key
        self.values[self._views[pattern]] = values

    def as_dict(self) -> dict[str, float]:
        """Name → value mapping (for logs and errors)."""
        return dict(zip(self.schema.names, self.values.tolist()))
