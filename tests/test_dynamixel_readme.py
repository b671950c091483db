"""The README's mini-tier commands, run as written: the emulator follows the run config, and the robot walks.

The emulator once advanced its physics 5 ms per goal write (the platform's
200 Hz) while ``configs/mini_hubo_rx28.yaml`` ran at 100 Hz: the robot moved
at half speed and fell. Now ``--config`` gives the emulator the config's rate
and clock (``loop.clock: wall``: the physics keeps wall time), and a contradicting
option is refused. This test takes both commands from ``README.md``'s tier table,
runs the emulator exactly as written and the walk as written plus the port
(and a shorter walk, 4 steps, to keep the suite short): in real time, against
the physics emulator in its own process. On a machine too busy to keep real
time (the loop below 90 % of its rate) the robot falls, since the physics keeps
wall time; the test then skips, naming the rate and load. A driver fault fails.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from conductor_drivers.dynamixel.emulator.cli import main

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def readme_commands() -> tuple[list[str], list[str]]:
    """The mini tier's emulator and run commands, from the README's table."""
    row = next(line for line in (ROOT / "README.md").read_text().splitlines() if line.startswith("| mini "))
    emulate, run = (shlex.split(cmd) for cmd in re.findall(r"`(conductor (?:emulate|run) [^`]+)`", row))
    return emulate, run


def test_a_rate_or_clock_contradicting_the_config_is_refused(capsys):
    config = "configs/mini_hubo_rx28.yaml"
    assert main(["--config", str(ROOT / config), "--physics", "mujoco", "--rate", "200"]) == 2
    assert "--rate 200 contradicts" in capsys.readouterr().err
    assert main(["--config", str(ROOT / config), "--physics", "mujoco", "--clock", "lockstep"]) == 2
    assert "loop.clock (realtime)" in capsys.readouterr().err
    assert main(["--config", str(ROOT / config)]) == 2
    assert "give --physics mujoco or pybullet" in capsys.readouterr().err


@pytest.mark.slow
def test_the_readme_commands_walk_mini_hubo_in_real_time(tmp_path):
    emulate, run = readme_commands()
    assert emulate[:3] == ["conductor", "emulate", "dynamixel"] and "--config" in emulate
    assert run[-2:] == ["--set", "driver.options.port=/dev/pts/N"]
    emulator = subprocess.Popen([str(BIN / "conductor"), *emulate[1:]], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        port = emulator.stdout.readline().strip()
        assert port.startswith("/dev/pts/"), emulator.stderr.read()
        out = tmp_path / "walk"
        command = [str(BIN / "conductor"), *run[1:-1], f"driver.options.port={port}", "--set", "script.steps=4",
                   "--set", "record.rerun=false", "--out", str(out), "--quiet"]
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    finally:
        emulator.terminate()
        emulator.wait(timeout=10)
    summary = json.loads((out / "summary.json").read_text())
    achieved = summary["loop"]["achieved_rate_hz"]
    if summary["outcome"] == "fell" and achieved < 0.9 * summary["rate_hz"]:
        # the physics keeps wall time and the late loop does not: the machine, not the tier (a driver fault fails)
        pytest.skip(f"the loop ran {achieved:.1f} Hz of {summary['rate_hz']:g} (load {os.getloadavg()[0]:.1f}): "
                    "this machine did not keep real time, and the robot fell")
    assert done.returncode == 0, done.stdout + done.stderr
    figures = summary["script"]
    assert summary["clock"] == "wall" and summary["rate_hz"] == 50.0
    assert figures["completed"] and not figures["fell"], figures
    assert abs(figures["distance_m"] - figures["planned_distance_m"]) < 0.2 * figures["planned_distance_m"]
    print("README walk:", summary["loop"]["achieved_rate_hz"], "Hz,", summary["loop"]["overruns"], "overruns of",
          summary["loop"]["ticks"], "ticks,", figures["zmp_inside_pct"], "% ZMP inside,", os.getloadavg())
