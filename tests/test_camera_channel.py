"""The camera channel: frames rendered every N ticks, handed to the algorithms that read them, in the recording.

A 1 s MuJoCo stand with a probe algorithm that declares ``reads_images = ("head",)`` and
notes every frame it is handed; the Parquet log, the summary and ``run.rrd`` are read back.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from rerun.chunk import RrdReader

from conductor.assembly import assemble
from conductor.config import load_config
from conductor.errors import ConfigError
from conductor.runtime import run

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
#: 1 s at 200 Hz; frames at 20 Hz: every 10 ticks, 20 frames.
BASE = ["record.robot=false", "camera.rate=20"]
TICKS, EVERY = 200, 10

PROBE_SCRIPT = """
import numpy as np

from conductor.algorithm import Algorithm


class Probe(Algorithm):
    name = "probe"
    reads = ("time",)
    reads_images = ("head",)

    def __init__(self, platform):
        super().__init__(platform)
        self.seen = []

    def step(self, state):
        frame = self.frames.get("head")
        if frame is not None and (not self.seen or self.seen[-1][0] != frame.index):
            self.seen.append((frame.index, frame.tick, frame.stamp, state["time"], list(frame.image.shape),
                              frame.image.flags.writeable, float(frame.image.mean())))

    def metrics(self):
        return {"seen": self.seen}


def build(ctx):
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    ctx.add(Probe(ctx.platform))
    ctx.duration = 1.0
"""


@pytest.fixture(scope="module")
def probe_script(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scripts") / "probe.py"
    path.write_text(textwrap.dedent(PROBE_SCRIPT))
    return path


def run_probe(tmp_path: Path, script: Path, overrides: list[str]) -> tuple[dict, pd.DataFrame, Path]:
    result = run(load_config(CONFIG, BASE + overrides), script, tmp_path / "out", config_name=str(CONFIG))
    if result.outcome == "driver_fault" and "render" in result.message:
        pytest.skip(f"headless rendering unavailable: {result.message}")
    assert result.ok, result.message
    return result.summary, pd.read_parquet(tmp_path / "out" / "log"), tmp_path / "out" / "run.rrd"


def camera_rows(rrd: Path) -> pd.DataFrame:
    """Every temporal row of ``camera/head`` in the recording, by ``sim_time``."""
    frames = [c.to_record_batch().to_pandas() for c in RrdReader(rrd).stream().to_chunks()
              if c.entity_path == "/camera/head" and not c.is_static]
    return pd.concat(frames).sort_values("sim_time", ignore_index=True) if frames else pd.DataFrame()


def decode(row: pd.Series) -> np.ndarray:
    """The RGB image of one recorded row (JPEG or raw)."""
    if "EncodedImage:blob" in row:
        data = np.asarray(row["EncodedImage:blob"][0], dtype=np.uint8)
        return cv2.imdecode(data, cv2.IMREAD_COLOR)[:, :, ::-1]
    width, height = row["Image:format"][0]["width"], row["Image:format"][0]["height"]
    return np.asarray(row["Image:buffer"][0], dtype=np.uint8).reshape(height, width, 3)


def test_frames_every_n_ticks_reach_the_reader_in_the_tick_they_are_taken(tmp_path, probe_script):
    summary, log, rrd = run_probe(tmp_path, probe_script, ["camera.record_every=2"])
    assert summary["ticks"] == TICKS
    camera = summary["camera"]
    assert camera["every_ticks"] == EVERY and camera["frames"] == {"head": TICKS // EVERY}
    # camera.head.stamp holds each frame's capture time until the next frame
    stamp, count = log["camera.head.stamp"].to_numpy(), log["camera.head.frames"].to_numpy()
    taken = log["tick"].to_numpy() // EVERY * EVERY
    np.testing.assert_allclose(stamp, taken * 0.005, atol=1e-9)
    np.testing.assert_array_equal(count, log["tick"].to_numpy() // EVERY + 1)
    # the probe was handed every frame, read-only, in the tick it was taken, at the declared size
    seen = summary["algorithms"]["probe"]["seen"]
    assert [s[0] for s in seen] == list(range(TICKS // EVERY))
    for index, tick, stamp, now, shape, writeable, _ in seen:
        assert tick == index * EVERY and stamp == pytest.approx(tick * 0.005) and now == pytest.approx(stamp)
        assert shape == [240, 320, 3] and not writeable
    # every second frame is in the recording, JPEG-compressed, at its capture time, and it is that frame
    rows = camera_rows(rrd)
    assert camera["frames_recorded"] == len(rows) == TICKS // EVERY // 2
    assert (rows["EncodedImage:media_type"].map(lambda m: m[0]) == "image/jpeg").all()
    times = rows["sim_time"].dt.total_seconds().to_numpy()
    np.testing.assert_allclose(times, [s[2] for s in seen[::2]], atol=1e-9)
    means = np.array([decode(row).mean() for _, row in rows.iterrows()])
    np.testing.assert_allclose(means, [s[6] for s in seen[::2]], atol=1.5)  # JPEG changes pixels, not the picture


def test_raw_frames_are_recorded_exactly(tmp_path, probe_script):
    summary, _, rrd = run_probe(tmp_path, probe_script, ["camera.jpeg_quality=0", "camera.rate=5"])
    rows = camera_rows(rrd)
    seen = summary["algorithms"]["probe"]["seen"]
    assert len(rows) == len(seen) == 5
    for (_, row), s in zip(rows.iterrows(), seen):
        image = decode(row)
        assert list(image.shape) == s[4] and image.mean() == pytest.approx(s[6], abs=1e-9)


def test_no_camera_read_no_camera_in_the_run(tmp_path):
    config = load_config(CONFIG, BASE + ["script.duration=0.2"])
    assembly = assemble(config=config, script=ROOT / "scripts" / "stand.py", config_name=str(CONFIG))
    assert assembly.camera is None
    assert not [n for n in assembly.schema.names if n.startswith("camera.")]
    result = run(config, ROOT / "scripts" / "stand.py", tmp_path / "out", config_name=str(CONFIG))
    assert result.ok and result.summary["camera"] is None


def test_config_cameras_record_without_a_reader(tmp_path):
    config = load_config(CONFIG, BASE + ["script.duration=0.5", "camera.sensors=[head]"])
    result = run(config, ROOT / "scripts" / "stand.py", tmp_path / "out", config_name=str(CONFIG))
    assert result.ok, result.message
    assert result.summary["camera"]["frames"] == {"head": 10}  # 0.5 s at 20 Hz
    assert len(camera_rows(tmp_path / "out" / "run.rrd")) == 10


def test_unknown_camera_and_imageless_driver_are_bad_input(tmp_path, probe_script):
    with pytest.raises(ConfigError, match=r"camera\.sensors\[0\]: platform mini_hubo has no camera 'eye'"):
        assemble(config=load_config(CONFIG, ["camera.sensors=[eye]"]), script=ROOT / "scripts" / "stand.py")
    wire = ROOT / "configs" / "mini_hubo_rx28.yaml"
    with pytest.raises(ConfigError, match=r"algorithm probe: reads_images: camera 'head': driver 'dynamixel' "
                                          r"renders no camera images"):
        assemble(config=load_config(wire), script=probe_script, config_name=str(wire))
