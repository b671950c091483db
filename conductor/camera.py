"""Cameras in the state-variable framework: frames beside the float state, decimated, recorded.

Images do not fit the flat float64 state (:mod:`conductor.state`), so they travel
on a channel of their own:

- an algorithm declares the cameras it needs, ``reads_images = ("head",)``; the run
  renders exactly the cameras some algorithm reads, plus those the config's
  ``camera.sensors`` names (to record them). A run with neither has no
  :class:`CameraFeed` at all: the loop then pays nothing per tick for cameras;
- every :attr:`CameraFeed.every` ticks, right after ``driver.read``, the feed asks
  the driver for each camera's image (:meth:`conductor.driver.Driver.camera_image`;
  a simulator renders it from the same physics state the read measured) and keeps it
  as the camera's latest :class:`Frame`;
- an algorithm reads ``self.frames["head"]`` (a read-only mapping the feed fills):
  the latest frame, its capture time ``stamp`` and ``tick``, or no entry before the
  first frame. The state carries ``camera.<name>.stamp`` [s] (capture time of the
  latest frame, NaN before the first) and ``camera.<name>.frames`` (frames so far),
  so the log shows when every frame was taken;
- with ``camera.record`` and ``record.rerun``, every ``record_every``-th frame goes to
  the recording as ``camera/<name>`` on the ``sim_time`` timeline (``rr.Image``,
  JPEG-compressed by rerun when ``jpeg_quality`` > 0). The control loop only hands the
  frame over: compression and logging run in the recorder's writer thread
  (:meth:`conductor.recording.Recorder.log_at`).

Rendering costs the tick it happens in (it is part of the ``read`` stage of the
loop timing); :meth:`CameraFeed.metrics` reports the time spent.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import rerun as rr

from conductor.driver import Driver
from conductor.errors import ConfigError, DriverError
from conductor.platform import Platform
from conductor.state import Schema, State, Variable


@dataclass
class CameraConfig:
    """Camera frames of a run (the run config's ``camera:`` section).

    Attributes:
        rate: frames per second of run time, per camera [Hz]; a frame is taken every
            ``round(1 / (rate · period))`` ticks (every tick at most).
        sensors: cameras rendered (and recorded) even when no algorithm reads them.
        record: log frames to the rerun recording (when ``record.rerun`` is on).
        record_every: log every N-th frame (1: all of them).
        jpeg_quality: JPEG quality of the recorded frames, 1–100; 0 records raw RGB.
    """

    rate: float = field(default=5.0, metadata={"min": 0.01, "max": 10000.0})
    sensors: list[str] = field(default_factory=list)
    record: bool = True
    record_every: int = field(default=1, metadata={"min": 1, "max": 100000})
    jpeg_quality: int = field(default=85, metadata={"min": 0, "max": 100})


@dataclass(frozen=True)
class Frame:
    """One camera image and when it was taken.

    Attributes:
        sensor: camera name.
        image: RGB image, (height, width, 3) uint8, read-only.
        stamp: run time of the tick whose read it was rendered with [s].
        tick: that tick.
        index: frame number of this camera, from 0.
    """

    sensor: str
    image: np.ndarray
    stamp: float
    tick: int
    index: int


def entity(sensor: str) -> str:
    """Rerun entity of camera ``sensor``'s frames: ``camera/<name>``."""
    return f"camera/{sensor}"


def camera_variables(sensor: str) -> list[Variable]:
    """The state variables of camera ``sensor``: the latest frame's capture time and the frame count."""
    return [Variable(f"camera.{sensor}.stamp", "s", f"capture time of camera {sensor}'s latest frame"),
            Variable(f"camera.{sensor}.frames", "1", f"frames taken by camera {sensor}")]


class CameraFeed:
    """Takes, hands out and records the frames of a run's cameras (see the module docstring).

    Built by :func:`camera_feed`, which checks every name first.

    Args:
        config: the ``camera:`` section.
        driver: what renders the images.
        sensors: the cameras, in platform declaration order.
        period: control period [s].
    """

    def __init__(self, config: CameraConfig, driver: Driver, sensors: Sequence[str], period: float):
        self.config = config
        self.driver = driver
        self.sensors = tuple(sensors)
        self.every = max(1, int(round(1.0 / (config.rate * period))))
        """Ticks from one frame to the next."""
        self._latest: dict[str, Frame] = {}
        self.latest: Mapping[str, Frame] = MappingProxyType(self._latest)
        """Camera name → latest frame (read-only; what algorithms see as ``self.frames``)."""
        self._index: dict[str, tuple[int, int]] = {}
        self._recorder = None
        self._render_seconds: list[float] = []
        self._recorded = 0

    def variables(self) -> list[Variable]:
        """``camera.<name>.stamp`` and ``camera.<name>.frames`` of every camera."""
        return [v for name in self.sensors for v in camera_variables(name)]

    def bind(self, schema: Schema) -> None:
        """Resolve the camera variables once."""
        self._index = {n: (schema.index(f"camera.{n}.stamp"), schema.index(f"camera.{n}.frames"))
                       for n in self.sensors}

    def attach(self, recorder) -> None:
        """Record frames through ``recorder`` (a :class:`~conductor.recording.Recorder` with rerun on)."""
        if self.config.record and recorder.rec is not None:
            self._recorder = recorder

    def capture(self, tick: int, state: State) -> None:
        """On every :attr:`every`-th tick, take a frame from each camera (after ``driver.read``).

        Raises:
            DriverError: the driver gave no image, or one of the wrong shape (naming the camera).
        """
        if tick % self.every:
            return
        stamp = state["time"]
        for name in self.sensors:
            started = time.perf_counter()
            image = self.driver.camera_image(name)
            self._render_seconds.append(time.perf_counter() - started)
            if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
                got = "nothing" if image is None else f"{getattr(image, 'shape', type(image).__name__)}"
                raise DriverError.compose("driver", f"{self.driver.name} camera {name!r}",
                                          f"gave {got} where an RGB image (height, width, 3) uint8 was due")
            image.flags.writeable = False
            count = self._latest[name].index + 1 if name in self._latest else 0
            self._latest[name] = Frame(name, image, float(stamp), tick, count)
            stamp_at, frames_at = self._index[name]
            state.values[stamp_at], state.values[frames_at] = stamp, count + 1
            if self._recorder is not None and count % self.config.record_every == 0:
                self._recorder.log_at(entity(name), float(stamp), self._archetype(image))
                self._recorded += 1

    def _archetype(self, image: np.ndarray):
        """A callable building the frame's rerun archetype (run in the recorder's writer thread)."""
        quality = self.config.jpeg_quality
        if quality == 0:
            return lambda: rr.Image(image, color_model="RGB")
        return lambda: rr.Image(image, color_model="RGB").compress(jpeg_quality=quality)

    def metrics(self) -> dict[str, Any]:
        """Frames taken and recorded per run, the decimation and the rendering time."""
        render = np.asarray(self._render_seconds) * 1e3
        return {"sensors": list(self.sensors), "every_ticks": self.every,
                "frames": {n: (f.index + 1) for n, f in self._latest.items()},
                "frames_recorded": self._recorded,
                "render_ms_mean": float(render.mean()) if render.size else None,
                "render_ms_max": float(render.max()) if render.size else None,
                "render_s_total": float(render.sum() / 1e3)}


def camera_feed(config: CameraConfig, platform: Platform, driver: Driver, algorithms: Sequence[Any],
                period: float, config_name: str = "<config>") -> CameraFeed | None:
    """The run's camera feed, or None when no algorithm reads images and ``camera.sensors`` is empty.

    Hands each image-reading algorithm the feed's :attr:`CameraFeed.latest` as its ``frames``.

    Raises:
        ConfigError: a camera the platform does not declare (naming the algorithm or
            ``camera.sensors`` and the platform's cameras), or a driver that renders no images.
    """
    declared = [s.name for s in platform.sensors_of("camera")]
    wanted: dict[str, str] = {}
    for i, name in enumerate(config.sensors):
        wanted.setdefault(name, f"{config_name}: camera.sensors[{i}]")
    for algorithm in algorithms:
        for name in getattr(algorithm, "reads_images", ()):
            wanted.setdefault(name, f"algorithm {algorithm.name}: reads_images")
    if not wanted:
        return None
    for name, where in wanted.items():
        if name not in declared:
            raise ConfigError(f"{where}: platform {platform.name} has no camera {name!r} (cameras: {declared})")
    if type(driver).camera_image is Driver.camera_image:
        first = next(iter(wanted.items()))
        raise ConfigError(f"{first[1]}: camera {first[0]!r}: driver {driver.name!r} renders no camera images")
    feed = CameraFeed(config, driver, [n for n in declared if n in wanted], period)
    for algorithm in algorithms:
        if getattr(algorithm, "reads_images", ()):
            algorithm.frames = feed.latest
    return feed
