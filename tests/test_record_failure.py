"""A recording that cannot be written stops the run: safe state, what was written kept, a summary (docs/lifecycle.md).

Three ways the disk refuses: a full 3 MiB file system (a real tmpfs, needs root),
the file size limit hitting the ``.rrd`` (rerun's writer dies), and the limit
hitting a Parquet part. Each run is ``conductor run`` in its own process.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from lifecycle_fixtures import WAIT, ToyRun, rrd_verifies

ROOT = Path(__file__).resolve().parents[1]


def file_size_limit(limit: int):
    """preexec_fn: cap every file the child writes at ``limit`` bytes (Python ignores SIGXFSZ, so writes fail)."""
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MiB tmpfs, unmounted afterwards."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root; the RLIMIT_FSIZE tests cover the non-root case")
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mount)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    yield mount
    subprocess.run(["umount", str(mount)], check=True)


@pytest.mark.slow
def test_a_full_disk_stops_a_walk_before_the_recording_breaks(small_disk):
    """Mini-Hubo standing in MuJoCo into 3 MiB: the run stops early, the .rrd still verifies."""
    out = small_disk / "run"
    done = subprocess.run([sys.executable, "-m", "conductor.cli", "run", "mini_hubo_mujoco", "stand", "--out",
                           str(out), "--quiet", "--set", "script.duration=60"], capture_output=True, text=True,
                          timeout=WAIT * 3)
    assert done.returncode == 1, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "record_error"
    assert summary["record_error"]["errno"] == errno.ENOSPC and summary["record_error"]["errno_name"] == "ENOSPC"
    assert str(out) in summary["message"] and "No space left on device" in summary["message"]
    assert summary["sim_time"] < 60.0 and summary["ticks"] - summary["record_error"]["tick"] <= 2
    log = pd.read_parquet(out / "log")
    assert len(log) == summary["rows_recorded"] == summary["ticks"]  # every tick run is in the log
    assert rrd_verifies(out / "run.rrd").returncode == 0
    assert "outcome: record_error" in done.stdout


def test_a_file_size_limit_on_the_rrd_stops_the_run(toy_plugin, tmp_path):
    """rerun's writer dies on EFBIG: the run stops, the Parquet log stays whole, the process exits."""
    toy = ToyRun(tmp_path, toy_plugin, clock="lockstep", sets=("loop.rate=1000",), preexec=file_size_limit(256 * 1024))
    assert toy.finish() == 1, toy.stderr
    summary = toy.summary()
    assert summary["outcome"] == "record_error", summary["message"]
    assert summary["record_error"]["file"] == str(toy.out / "run.rrd")
    assert summary["record_error"]["errno_name"] == "EFBIG"
    assert summary["ticks"] - summary["record_error"]["tick"] <= 2
    assert toy.calls() == ["configure", "activate", "safe_state", "close"]
    assert len(toy.log()) == summary["rows_recorded"] == summary["ticks"]


def test_a_file_size_limit_on_a_parquet_part_stops_the_run(toy_plugin, tmp_path):
    """The first part cannot be written: nothing half-written is left in log/, and the run stops at once."""
    toy = ToyRun(tmp_path, toy_plugin, sets=("record.rerun=false",), preexec=file_size_limit(8 * 1024))
    assert toy.finish() == 1, toy.stderr
    summary = toy.summary()
    part = toy.out / "log" / "part-00000.parquet"
    assert summary["outcome"] == "record_error"
    failed_at = summary["record_error"].pop("tick")
    assert summary["record_error"] == {"file": str(part), "errno": errno.EFBIG, "errno_name": "EFBIG",
                                       "message": f"{part}: File too large (errno 27 EFBIG)"}
    assert summary["rows_recorded"] == 0 and not list((toy.out / "log").iterdir())
    assert failed_at >= 49 and summary["ticks"] - failed_at <= 2  # the tick after the failure stops the run
    assert toy.calls() == ["configure", "activate", "safe_state", "close"]
