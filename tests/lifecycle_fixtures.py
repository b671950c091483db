"""A toy run in its own process, stopped from outside: what the lifecycle and record-failure tests share.

:class:`ToyRun` starts ``conductor run`` on the third-party toy plugin (a wall-clock
loop at 100 Hz that runs until stopped) with its own registry of live runs
(``XDG_RUNTIME_DIR``), and reads back what the run left: exit status, summary,
log, recording and the driver's journal of lifecycle calls.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

#: Longest wait for a subprocess run to reach a state [s] (loaded CI machines are slow to start Python).
WAIT = 120.0

TOY_CONFIG = """
platform: toy_arm
driver:
  name: toy_kinematic
  options:
    journal: {journal}
loop:
  rate: 100
  clock: {clock}
safety:
  ramp_time: 0.0
"""

WAVE = """
def build(ctx):
    ctx.add("toy_wave", amplitude=0.2)
    ctx.duration = {duration}
"""


def rrd_verifies(path: Path) -> subprocess.CompletedProcess:
    """``rerun rrd verify PATH`` (the CLI installed beside this Python)."""
    rerun = Path(sys.executable).with_name("rerun")
    return subprocess.run([str(rerun), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=WAIT)


class ToyRun:
    """``conductor run`` of the toy plugin in a subprocess.

    Args:
        tmp_path: folder for the config, script, outputs and registry.
        plugin: the toy plugin's install folder (the ``toy_plugin`` fixture).
        out: output directory (default ``tmp_path / "out"``).
        duration: the script's duration [s].
        clock: ``wall`` or ``lockstep``.
        sets: extra ``--set`` overrides.
        preexec: run in the child before exec (resource limits, signal dispositions).
    """

    def __init__(self, tmp_path: Path, plugin: Path, *, out: Path | None = None, duration: float = 600.0,
                 clock: str = "wall", sets: tuple[str, ...] = (), preexec=None, name: str = "toy"):
        self.tmp = tmp_path
        self.out = out or tmp_path / "out"
        self.journal = tmp_path / f"{name}-journal.txt"
        config = tmp_path / f"{name}.yaml"
        config.write_text(TOY_CONFIG.format(journal=self.journal, clock=clock))
        script = tmp_path / f"{name}_wave.py"
        script.write_text(WAVE.format(duration=duration))
        command = [sys.executable, "-m", "conductor.cli", "run", str(config), str(script), "--out", str(self.out),
                   "--quiet"]
        for item in sets:
            command += ["--set", item]
        self.proc = subprocess.Popen(command, env=toy_env(tmp_path, plugin), stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, preexec_fn=preexec)
        self.stdout = self.stderr = ""

    def wait_until_recording(self) -> None:
        """Block until the first Parquet part exists: the loop is running."""
        deadline = time.monotonic() + WAIT
        while not (self.out / "log" / "part-00000.parquet").exists():
            if self.proc.poll() is not None:
                self.finish()
                pytest.fail(f"the run ended before recording (exit {self.proc.returncode}): {self.stderr}")
            if time.monotonic() > deadline:
                pytest.fail("the run did not start recording")
            time.sleep(0.05)

    def finish(self) -> int:
        """Wait for the process; return its exit status."""
        self.stdout, self.stderr = self.proc.communicate(timeout=WAIT)
        return self.proc.returncode

    def summary(self) -> dict:
        return json.loads((self.out / "summary.json").read_text())

    def log(self) -> pd.DataFrame:
        return pd.read_parquet(self.out / "log")

    def calls(self) -> list[str]:
        """The driver's lifecycle calls, in order."""
        return self.journal.read_text().split()


def toy_env(tmp_path: Path, plugin: Path) -> dict[str, str]:
    """Environment of a child that sees the toy plugin and keeps its run registry under ``tmp_path``."""
    runtime = tmp_path / "xdg-runtime"
    runtime.mkdir(exist_ok=True, mode=0o700)
    path = os.pathsep.join(p for p in (str(plugin), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, "XDG_RUNTIME_DIR": str(runtime), "PYTHONUNBUFFERED": "1"}


def conductor(tmp_path: Path, plugin: Path, *args: str) -> subprocess.CompletedProcess:
    """``conductor ARGS`` in a child with :func:`toy_env`."""
    return subprocess.run([sys.executable, "-m", "conductor.cli", *args], env=toy_env(tmp_path, plugin),
                          capture_output=True, text=True, timeout=WAIT)
