"""Every way a run is stopped from outside leaves the robot safe and the data whole (docs/lifecycle.md).

Each run is ``conductor run`` in its own process on the toy plugin (wall clock,
100 Hz, runs until stopped); the test stops it with a real signal or with
``conductor estop`` from another process, then reads what is on disk.
"""

from __future__ import annotations

import json
import os
import signal
import textwrap

import pandas as pd
import pytest
from lifecycle_fixtures import ToyRun, conductor, rrd_verifies

from conductor.config import DriverConfig, LoopConfig, RunConfig, SafetyConfig
from conductor.errors import ConfigError
from conductor.runtime import run


def assert_closed_cleanly(toy: ToyRun, outcome: str, stop_code: int) -> dict:
    """Outcome in the summary; safe state then close; a verified .rrd; a log whose last row carries the stop."""
    summary = toy.summary()
    assert summary["outcome"] == outcome, summary["message"]
    assert toy.calls() == ["configure", "activate", "safe_state", "close"]
    verify = rrd_verifies(toy.out / "run.rrd")
    assert verify.returncode == 0, verify.stderr
    log = toy.log()
    assert len(log) == summary["rows_recorded"] == summary["ticks"] > 0
    assert log["loop.stop"].iloc[-1] == stop_code and (log["loop.stop"].iloc[:-1] == 0).all()
    assert not (toy.out / ".conductor.reserve").exists()
    return summary


@pytest.mark.parametrize("signum, outcome, code", [
    (signal.SIGTERM, "terminated", 2),
    (signal.SIGHUP, "terminated", 2),
    (signal.SIGINT, "interrupted", 1),
], ids=["SIGTERM", "SIGHUP", "SIGINT"])
def test_a_signal_stops_the_run_at_a_tick_boundary(toy_plugin, tmp_path, signum, outcome, code):
    toy = ToyRun(tmp_path, toy_plugin)
    toy.wait_until_recording()
    toy.proc.send_signal(signum)
    assert toy.finish() == 128 + signum, toy.stderr
    summary = assert_closed_cleanly(toy, outcome, code)
    assert summary["signal"] == signal.Signals(signum).name and summary["signal_number"] == signum
    assert f"outcome: {outcome}: {outcome} by {signal.Signals(signum).name} at t=" in toy.stdout


def test_sigint_stops_a_background_run_that_inherited_it_ignored(toy_plugin, tmp_path):
    """``cmd &`` in a non-interactive shell starts the run with SIGINT ignored: it must still stop on it."""
    toy = ToyRun(tmp_path, toy_plugin, preexec=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    toy.wait_until_recording()
    toy.proc.send_signal(signal.SIGINT)
    assert toy.finish() == 130, toy.stderr
    assert_closed_cleanly(toy, "interrupted", 1)


def test_estop_from_another_process_latches_and_ends_the_run(toy_plugin, tmp_path):
    toy = ToyRun(tmp_path, toy_plugin)
    toy.wait_until_recording()
    sent = conductor(tmp_path, toy_plugin, "estop", str(toy.out))
    assert sent.returncode == 0, sent.stderr
    assert f"pid {toy.proc.pid}" in sent.stdout and sent.stdout.rstrip().endswith("stopped")
    assert toy.finish() == 1, toy.stderr
    summary = assert_closed_cleanly(toy, "e-stop", 3)
    assert summary["signal"] == "SIGUSR1" and "latched in its safe state (hold)" in summary["message"]


def test_estop_without_out_dir_stops_every_run(toy_plugin, tmp_path):
    runs = [ToyRun(tmp_path, toy_plugin, out=tmp_path / f"out{i}", name=f"toy{i}") for i in range(2)]
    for toy in runs:
        toy.wait_until_recording()
    sent = conductor(tmp_path, toy_plugin, "estop")
    assert sent.returncode == 0, sent.stderr
    assert sent.stdout.count("stopped") == 2
    for toy in runs:
        assert toy.finish() == 1
        assert_closed_cleanly(toy, "e-stop", 3)
    nothing = conductor(tmp_path, toy_plugin, "estop")  # the registry is empty again
    assert nothing.returncode == 1 and "no running conductor run found" in nothing.stderr


def test_estop_of_an_idle_directory_is_bad_input(toy_plugin, tmp_path):
    done = conductor(tmp_path, toy_plugin, "estop", str(tmp_path))
    assert done.returncode == 2 and "no live conductor run uses this directory" in done.stderr


def test_a_busy_out_dir_is_refused_naming_the_other_run(toy_plugin, tmp_path):
    first = ToyRun(tmp_path, toy_plugin, name="first")
    first.wait_until_recording()
    second = ToyRun(tmp_path, toy_plugin, name="second", duration=0.2)
    assert second.finish() == 2
    assert f"in use by pid {first.proc.pid}" in second.stderr and "first.yaml" in second.stderr
    assert not second.journal.exists()  # the second run never touched its driver
    first.proc.send_signal(signal.SIGTERM)
    assert first.finish() == 143
    assert first.summary()["outcome"] == "terminated"  # the refused run did not disturb the first's outputs


WAVE = """
def build(ctx):
    ctx.add("toy_wave", amplitude=0.2)
    ctx.duration = {duration}
"""


def toy_config(**driver_options) -> RunConfig:
    return RunConfig(platform="toy_arm", driver=DriverConfig(name="toy_kinematic", options=driver_options),
                     loop=LoopConfig(rate=100.0), safety=SafetyConfig(ramp_time=0.0))


def test_a_new_run_archives_the_previous_outputs(toy_plugin, tmp_path):
    """A failed run after a finished one: its own summary is current, the earlier one archived whole."""
    script = tmp_path / "wave.py"
    script.write_text(textwrap.dedent(WAVE.format(duration=1.0)))
    out = tmp_path / "out"
    first = run(toy_config(), script, out)
    assert first.ok and first.summary["archived_previous_run"] is None
    second = run(toy_config(fail_at=0.3), script, out)
    assert second.outcome == "driver_fault" and second.exit_status == 1
    archived = second.summary["archived_previous_run"]
    assert archived and archived.startswith(str(out / "archive"))
    assert json.loads((out / "summary.json").read_text())["outcome"] == "driver_fault"
    assert json.loads((out / "archive" / os.path.basename(archived) / "summary.json").read_text())["outcome"] == \
        "completed"
    assert len(pd.read_parquet(out / "log")) == second.summary["rows_recorded"] == 30  # no part of the first run
    assert len(pd.read_parquet(f"{archived}/log")) == 100
    assert second.summary["fault"] == {"kind": "no_reply", "device": "toy encoder 2", "ids": [2], "joints": ["J2"],
                                       "hint": "check the toy's cable",
                                       "message": "toy_kinematic: joint J2 encoder stopped answering"}


def test_an_out_dir_that_is_a_file_is_bad_input(toy_plugin, tmp_path):
    script = tmp_path / "wave.py"
    script.write_text(textwrap.dedent(WAVE.format(duration=1.0)))
    (tmp_path / "taken").write_text("not a directory")
    with pytest.raises(ConfigError, match=r"--out .*taken: is a file, not a directory"):
        run(toy_config(), script, tmp_path / "taken")
    with pytest.raises(ConfigError, match=r"--out .*taken/sub: cannot write there: Not a directory \(ENOTDIR\)"):
        run(toy_config(), script, tmp_path / "taken" / "sub")
