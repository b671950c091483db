"""Campaigns end to end: an embedded 2-worker cluster, an existing cluster started from the Dask CLI,
trials that fail every way, determinism by seed, SIGTERM/Ctrl-C and resume, loopback-only sockets.

Trials are tiny (0.3–1 s Mini-Hubo stands in MuJoCo, recording off). Nothing here depends on
speed: interruptions wait for results to appear, and the one timeout (a trial that hangs) is
many times a stand's wall time on a loaded machine.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest
import yaml
from rerun.chunk import RrdReader

from conductor.campaign.runner import run_campaign
from conductor.config import load_config
from conductor.runtime import run

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
FAULTY = Path(__file__).parent / "campaign_faulty.py"
DASK = Path(sys.executable).parent / "dask"
LOOPBACK = ("127.0.0.1", "::1")

pytestmark = pytest.mark.slow


def write_spec(path: Path, **fields) -> Path:
    path.write_text(yaml.safe_dump({"config": str(CONFIG), "script": str(FAULTY), **fields}, sort_keys=False))
    return path


def descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def listening(procs: list[psutil.Process]) -> set[tuple[str, int]]:
    """(address, port) of every listening TCP/UDP socket of ``procs``."""
    pids = {p.pid for p in procs}
    return {(c.laddr.ip, c.laddr.port) for c in psutil.net_connections(kind="inet")
            if c.pid in pids and (c.status == psutil.CONN_LISTEN or c.type == 2)}


def _cmdline(p: psutil.Process) -> str:
    try:
        return " ".join(p.cmdline())
    except psutil.NoSuchProcess:
        return ""


def survivors(procs: list[psutil.Process], within: float = 30.0) -> list[str]:
    """Command lines of the processes of ``procs`` still alive after ``within`` seconds (zombies count as gone)."""
    deadline = time.monotonic() + within
    while True:
        alive = []
        for p in procs:
            try:
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    alive.append(_cmdline(p))
            except psutil.NoSuchProcess:
                pass
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


class Watch(threading.Thread):
    """Collects the descendants of ``roots`` and every socket they and the roots listen on, until :meth:`stop`."""

    def __init__(self, roots: list[int]):
        super().__init__(daemon=True)
        self.roots, self.seen, self.done = roots, set(), threading.Event()
        self.procs: dict[int, psutil.Process] = {}
        self.cmdlines: dict[int, str] = {}
        self.start()

    def run(self):
        while not self.done.is_set():
            procs = [q for pid in self.roots for q in [psutil.Process(pid), *descendants(pid)]]
            for p in procs:
                if p.pid not in self.roots and p.pid not in self.procs:
                    self.procs[p.pid], self.cmdlines[p.pid] = p, _cmdline(p)
            self.seen |= listening(procs)
            time.sleep(0.2)

    def stop(self) -> Watch:
        self.done.set()
        self.join()
        return self


def results(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "results.parquet").set_index("index")


def test_embedded_cluster_records_every_failure_and_binds_only_loopback(tmp_path, capsys):
    spec = write_spec(tmp_path / "faults.yaml", timeout_s=10, record=True,
                      grid={"script.fault": ["none", "raise_in_build", "raise_mid_run", "segfault", "hang"]})
    before = {p.pid for p in descendants(os.getpid())}
    watch = Watch([os.getpid()])  # the embedded scheduler runs in this process
    try:
        code = run_campaign(spec, out=tmp_path / "out", workers=2, quiet=True)
    finally:
        watch.stop()
    assert code == 0
    frame = results(tmp_path / "out")
    assert list(frame["param.script.fault"]) == ["none", "raise_in_build", "raise_mid_run", "segfault", "hang"]
    assert list(frame["outcome"]) == ["completed", "bad_input", "error", "crashed", "timeout"]
    assert frame.loc[0, "success"] and not frame.loc[1:, "success"].any()
    assert re.search(r"build\(\) raised RuntimeError: raised in build on purpose \(at .*campaign_faulty\.py:\d+\)$",
                     frame.loc[1, "reason"])  # bad input: the script and line are named
    assert frame.loc[2, "reason"] == "RuntimeError: raised mid-run on purpose"
    assert frame.loc[3, "reason"].startswith("killed by SIGSEGV in File ")
    assert frame.loc[3, "exit_code"] == -signal.SIGSEGV
    assert frame.loc[4, "reason"] == "still running after 10 s; stopped"
    assert frame.loc[0, "script.final_time_s"] == pytest.approx(0.295)
    for trial in frame["trial"]:
        assert {"config.yaml", "stdout.txt", "stderr.txt", "result.json"} <= {
            p.name for p in (tmp_path / "out" / "trials" / trial).iterdir()}
    assert (tmp_path / "out" / "trials" / frame.loc[0, "trial"] / "run.rrd").stat().st_size > 0  # record: true
    assert "outcomes: bad_input 1, completed 1, crashed 1, error 1, timeout 1" in capsys.readouterr().out
    assert (tmp_path / "out" / "headline.png").stat().st_size > 1000
    entities = {c.entity_path for c in RrdReader(tmp_path / "out" / "campaign.rrd").stream().to_chunks()}
    assert {"/headline", "/table", "/trials/success"} <= entities
    # the engine listened (scheduler, nannies, workers), on loopback only
    assert len(watch.seen) >= 5 and all(ip in LOOPBACK for ip, _ in watch.seen), watch.seen
    # workers, fork servers and trials are gone; multiprocessing's resource tracker serves this (pytest)
    # process until it exits (the subprocess tests below check that a campaign's process leaves nothing)
    started = [p for pid, p in watch.procs.items()
               if pid not in before and "resource_tracker" not in watch.cmdlines[pid]]
    assert started and not survivors(started)


@pytest.fixture
def dask_cluster(tmp_path):
    """A scheduler and 2 workers started from the Dask CLI, every server on 127.0.0.1."""
    loopback = ["--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"]
    scheduler_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(DASK), "scheduler", "--port", "0", "--scheduler-file", str(scheduler_file),
                               *loopback], stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 120
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        for i in range(2):
            procs.append(subprocess.Popen([str(DASK), "worker", address, "--nthreads", "1", "--name", f"w{i}",
                                           *loopback], stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield address, procs
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_a_campaign_on_an_existing_cluster_gives_each_seed_the_figures_of_an_ordinary_run(tmp_path, dask_cluster):
    address, procs = dask_cluster
    spec = write_spec(tmp_path / "gravity.yaml", random={"world.gravity": {"uniform": [9.0, 10.5]}}, draws=2,
                      seeds=2, seed=3, plot={"y": "script.base_height_min_m"})
    watch = Watch([p.pid for p in procs])
    try:
        remote = subprocess.run([sys.executable, "-m", "conductor.cli", "campaign", str(spec), "--address", address,
                                 "--out", str(tmp_path / "remote")], capture_output=True, text=True, timeout=600)
    finally:
        watch.stop()
    assert remote.returncode == 0, remote.stderr
    assert f"engine: cluster {address} (2 workers)" in remote.stderr
    assert len(watch.seen) >= 5 and all(ip in LOOPBACK for ip, _ in watch.seen), watch.seen
    # the campaign retired its fork servers and their trials: the cluster is back to its own processes
    servers = [p for pid, p in watch.procs.items() if "conductor.campaign.forkserver" in watch.cmdlines[pid]]
    assert servers and not survivors(servers)
    assert all(psutil.Process(p.pid).is_running() for p in procs)
    frame = results(tmp_path / "remote")
    assert len(frame) == 4 and set(frame["outcome"]) == {"completed"}
    assert frame["param.world.gravity"].nunique() == 2 and frame["seed"].nunique() == 4  # 2 draws x 2 seeds
    assert frame["script.base_height_min_m"].nunique() == 2  # gravity moves the figure: the check below can fail
    # same seed, same result: each trial's config run here, in this process, gives its figures to the digit
    for index, row in frame.iterrows():
        trial = tmp_path / "remote" / "trials" / row["trial"]
        direct = run(load_config(trial / "config.yaml"), FAULTY, tmp_path / f"direct{index}", config_name="direct")
        assert json.loads((trial / "summary.json").read_text())["script"] == direct.summary["script"]
        assert row["script.base_height_min_m"] == direct.summary["script"]["base_height_min_m"]
        assert row["ticks"] == direct.summary["ticks"]


def start(spec: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "conductor.cli", "campaign", str(spec), "--out", str(out),
                             "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def finished(out: Path) -> dict[str, str]:
    return {p.parent.name: p.read_text() for p in (out / "trials").glob("*/result.json")}


def interrupt(spec: Path, out: Path, after: int, sig: int, group: bool) -> dict[str, str]:
    """Start the campaign, wait for ``after`` finished trials, send ``sig``; the finished results."""
    proc = start(spec, out)
    deadline = time.monotonic() + 300
    while len(finished(out)) < after and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    tree = descendants(proc.pid)
    os.killpg(proc.pid, sig) if group else proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert f"stopped by {signal.Signals(sig).name}" in err and "run the same command again to resume" in err
    assert tree and not survivors(tree)  # no orphan worker, server or trial
    return finished(out)


def test_sigterm_and_ctrl_c_keep_finished_trials_and_a_rerun_resumes(tmp_path):
    grid = {"world.gravity": [9.6, 9.7, 9.8, 9.9]}
    spec = write_spec(tmp_path / "resume.yaml", set=["script.duration=0.5"], grid=grid, seeds=2)
    out = tmp_path / "out"
    first = interrupt(spec, out, after=2, sig=signal.SIGTERM, group=False)
    assert 2 <= len(first) < 8
    second = interrupt(spec, out, after=len(first) + 1, sig=signal.SIGINT, group=True)  # Ctrl-C in a terminal
    assert all(second[k] == v for k, v in first.items()) and len(first) < len(second) < 8
    proc = start(spec, out)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert f"8 trials, {len(second)} finished before, {8 - len(second)} to run" in err
    final = finished(out)
    assert len(final) == 8 and all(final[k] == v for k, v in second.items())
    frame = results(out)
    assert len(frame) == 8 and set(frame["outcome"]) == {"completed"}
    # a spec that would change finished trials is refused, naming what changed
    write_spec(spec, set=["script.duration=0.5"], grid={"world.gravity": [9.65, 9.7, 9.8, 9.9]}, seeds=2)
    refused = subprocess.run([sys.executable, "-m", "conductor.cli", "campaign", str(spec), "--out", str(out)],
                             capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2
    assert "holds 2 finished trial(s) that this spec would not produce" in refused.stderr
    assert "world.gravity: 9.6 -> 9.65" in refused.stderr
    assert finished(out) == final
