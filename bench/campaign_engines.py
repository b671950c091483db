"""Ray against Dask distributed for campaigns, side by side on this machine (docs/campaigns.md, "Engine").

Needs both engines, which Conductor does not install together; in a scratch venv::

    python3 -m venv /tmp/engines && /tmp/engines/bin/pip install ray distributed psutil
    /tmp/engines/bin/python bench/campaign_engines.py [--tasks 200] [--workers 2]

For each engine: start-up of an embedded 2-worker cluster to the first result, per-task
overhead of no-op tasks (submitted together, and one at a time), the memory of every
process it started, the addresses its servers listen on, how long its processes take to
disappear when the driver gets SIGTERM with tasks running, and the time to start a
cluster from the engine's CLI on loopback and connect to it by address. Every process
a measurement starts, it ends (by pid). The machine is shared: final figures need a quiet one.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil

BIN = Path(sys.executable).parent
LOOPBACK = "127.0.0.1"


def noop(x):
    return x


def sleeper(x):
    time.sleep(120)
    return x


def tree(pid: int) -> list[psutil.Process]:
    try:
        p = psutil.Process(pid)
        return [p, *p.children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def rss_mb(procs: list[psutil.Process]) -> float:
    total = 0
    for p in procs:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total / 1e6


def listening(procs: list[psutil.Process]) -> list[str]:
    pids = {p.pid for p in procs}
    return sorted({f"{c.laddr.ip}:{c.laddr.port}" for c in psutil.net_connections(kind="inet")
                   if c.status == psutil.CONN_LISTEN and c.pid in pids})


def free_port() -> int:
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def start_embedded(engine: str, workers: int):
    """(submit, gather, shutdown) of an embedded cluster bound to loopback as far as the engine allows."""
    if engine == "dask":
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host=LOOPBACK,
                               dashboard_address=None, scheduler_kwargs={"dashboard_address": f"{LOOPBACK}:0"})
        client = Client(cluster)
        return (lambda f, x: client.submit(f, x, pure=False), client.gather,
                lambda: (client.close(), cluster.close()))
    import ray

    ray.init(num_cpus=workers, include_dashboard=False, _node_ip_address=LOOPBACK, log_to_driver=False)
    remote = {}

    def submit(f, x):
        remote.setdefault(f, ray.remote(f))
        return remote[f].remote(x)

    return submit, ray.get, ray.shutdown


def embedded(engine: str, workers: int, tasks: int) -> dict:
    started = time.perf_counter()
    submit, gather, shutdown = start_embedded(engine, workers)
    gather([submit(noop, 0)])
    out = {"engine": engine, "startup_s": time.perf_counter() - started}
    started = time.perf_counter()
    gather([submit(noop, i) for i in range(tasks)])
    out["per_task_batch_ms"] = 1e3 * (time.perf_counter() - started) / tasks
    started = time.perf_counter()
    for i in range(50):
        gather([submit(noop, i)])
    out["per_task_round_trip_ms"] = 1e3 * (time.perf_counter() - started) / 50
    procs = tree(os.getpid())
    out.update(processes=len(procs), rss_mb=rss_mb(procs), listening=listening(procs))
    started = time.perf_counter()
    shutdown()
    out["shutdown_s"] = time.perf_counter() - started
    return out


def hold(engine: str, workers: int) -> None:
    """Child of :func:`sigterm`: a cluster busy with sleeping tasks, then 'ready' on stdout."""
    submit, _, _ = start_embedded(engine, workers)
    futures = [submit(sleeper, i) for i in range(2 * workers)]
    time.sleep(3)
    print("ready", flush=True)
    time.sleep(300)
    del futures


def sigterm(engine: str, workers: int) -> dict:
    proc = subprocess.Popen([sys.executable, __file__, "--hold", engine, "--workers", str(workers)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert proc.stdout.readline().strip() == "ready"
    procs = tree(proc.pid)
    started = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    proc.wait(60)
    alive = procs
    while alive and time.perf_counter() - started < 20:
        alive = [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
        time.sleep(0.1)
    for p in alive:
        p.kill()
    return {"engine": engine, "processes": len(procs), "all_gone_s": None if alive else time.perf_counter() - started,
            "left_after_20s": len(alive)}


def external(engine: str, workers: int) -> dict:
    """Start a cluster from the engine's CLI on loopback, connect by address, run one task."""
    port = free_port()
    started = time.perf_counter()
    if engine == "dask":
        from distributed import Client

        flags = ["--host", LOOPBACK, "--no-dashboard", "--dashboard-address", f"{LOOPBACK}:0"]
        procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--port", str(port), *flags],
                                  stderr=subprocess.DEVNULL)]
        procs += [subprocess.Popen([str(BIN / "dask"), "worker", f"tcp://{LOOPBACK}:{port}", "--nthreads", "1",
                                    *flags], stderr=subprocess.DEVNULL) for _ in range(workers)]
        client = Client(f"tcp://{LOOPBACK}:{port}", timeout=60)
        client.wait_for_workers(workers, timeout=60)
        connected = time.perf_counter() - started
        assert client.submit(noop, 1).result() == 1
        client.close()
        mine = [q for p in procs for q in tree(p.pid)]
    else:
        import ray

        env = {**os.environ, "RAY_AUTH_MODE": "disabled"}  # 2.60 enables token auth on `ray start`
        subprocess.run([str(BIN / "ray"), "start", "--head", f"--node-ip-address={LOOPBACK}", f"--port={port}",
                        f"--num-cpus={workers}", "--include-dashboard=false", "--disable-usage-stats"],
                       check=True, capture_output=True, env=env)
        os.environ["RAY_AUTH_MODE"] = "disabled"
        ray.init(address=f"{LOOPBACK}:{port}", log_to_driver=False)
        connected = time.perf_counter() - started
        assert ray.get(ray.remote(noop).remote(1)) == 1
        ray.shutdown()
        session = Path("/tmp/ray/session_latest").resolve().name  # `ray start` daemonizes: find its processes
        roots = [p for p in psutil.process_iter(["cmdline"]) if session in " ".join(p.info["cmdline"] or [])]
        mine = list({q.pid: q for p in roots for q in tree(p.pid)}.values())
    out = {"engine": engine, "start_and_connect_s": connected, "listening": listening(mine)}
    for p in mine:
        p.terminate()
    _, alive = psutil.wait_procs(mine, timeout=10)
    for p in alive:
        p.kill()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--hold", help=argparse.SUPPRESS)
    parser.add_argument("--only", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.hold:
        return hold(args.hold, args.workers)
    if args.only:  # one measurement in a fresh process: engines keep global state
        kind, engine = args.only.split(":")
        result = {"embedded": lambda: embedded(engine, args.workers, args.tasks),
                  "sigterm": lambda: sigterm(engine, args.workers),
                  "external": lambda: external(engine, args.workers)}[kind]()
        print(json.dumps(result))
        return
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    for kind in ("embedded", "sigterm", "external"):
        for engine in ("dask", "ray"):
            done = subprocess.run([sys.executable, __file__, "--only", f"{kind}:{engine}", "--workers",
                                   str(args.workers), "--tasks", str(args.tasks)], capture_output=True, text=True)
            line = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else done.stderr.strip()[-300:]
            print(f"{kind:9s} {line}")
    print(f"load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
