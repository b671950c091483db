"""A campaign's output directory: manifest, one directory per trial, resume.

Layout of ``OUT``::

    campaign.json          the spec and every trial (index, id, parameters, seed)
    trials/<id>/           one ordinary run: config.yaml, summary.json, log/, stdout.txt,
                           stderr.txt, run.rrd (when recording), result.json (once finished)
    results.parquet        every finished trial (conductor.campaign.results)
    headline.png, campaign.rrd

A trial is finished when its ``result.json`` exists; it is written (atomically) by
the campaign as each trial's outcome arrives, so a stopped campaign keeps every
finished trial. Re-running a spec into the same ``OUT`` skips finished trials.
A trial's id is the head of its digest (:mod:`.trials`), so a changed spec
cannot reuse an old result by accident: :meth:`Store.open` refuses an ``OUT``
holding finished trials the new spec would not produce, naming what differs.
A spec that only adds trials (more seeds, more grid values) resumes.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import Any

import yaml

from conductor.campaign.launcher import NOT_FINAL
from conductor.campaign.spec import LoadedSpec
from conductor.campaign.trials import Trial
from conductor.errors import ConfigError

#: How many differing fields a refusal lists.
DIFFS_SHOWN = 5


class Store:
    """The output directory of one campaign, locked while a campaign runs in it.

    Args:
        out: the directory (created).
    """

    def __init__(self, out: str | Path):
        self.out = Path(out).resolve()
        self._lock_file = None

    def trial_dir(self, trial: Trial) -> Path:
        """Where ``trial`` runs."""
        return self.out / "trials" / trial.id

    def open(self, loaded: LoadedSpec, trials: list[Trial]) -> dict[str, dict[str, Any]]:
        """Lock the directory, check it against the spec, write the manifest; the finished results by trial id.

        Raises:
            ConfigError: another campaign holds the lock, or the directory holds finished
                trials of a different spec.
        """
        self.out.mkdir(parents=True, exist_ok=True)
        self._lock()
        manifest = self.out / "campaign.json"
        finished = self.finished()
        wanted = {t.id for t in trials}
        stale = sorted(set(finished) - wanted)
        if stale:
            old = json.loads(manifest.read_text()) if manifest.exists() else {"trials": []}
            raise ConfigError(self._refusal(old, stale, trials))
        _write_atomic(manifest, json.dumps({
            "name": loaded.name, "spec_file": str(loaded.path.resolve()),
            "spec": yaml.safe_load(loaded.path.read_text()),
            "trials": [{"index": t.index, "id": t.id, "params": t.params, "draw": t.draw,
                        "replicate": t.replicate, "seed": t.seed} for t in trials],
        }, indent=1, default=repr) + "\n")
        return {k: v for k, v in finished.items() if k in wanted}

    def finished(self) -> dict[str, dict[str, Any]]:
        """Every trial directory's ``result.json``, by trial id."""
        out = {}
        for path in sorted((self.out / "trials").glob("*/result.json")):
            try:
                out[path.parent.name] = json.loads(path.read_text())
            except json.JSONDecodeError:
                continue  # a torn write cannot happen (atomic), but a hand edit can: run it again
        return out

    def record(self, trial: Trial, outcome: dict[str, Any]) -> dict[str, Any] | None:
        """Write ``trial``'s ``result.json``; None (nothing written) for an outcome that is not final."""
        if outcome["outcome"] in NOT_FINAL:
            return None
        result = {"id": trial.id, "index": trial.index, "params": trial.params, "draw": trial.draw,
                  "replicate": trial.replicate, "seed": trial.seed, **outcome}
        directory = self.trial_dir(trial)
        directory.mkdir(parents=True, exist_ok=True)
        _write_atomic(directory / "result.json", json.dumps(result, indent=1, default=repr) + "\n")
        return result

    def close(self) -> None:
        """Release the lock."""
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None

    def _lock(self) -> None:
        path = self.out / "campaign.lock"
        handle = path.open("a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise ConfigError(f"{self.out}: a campaign is already running in this directory (pid {holder})") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        self._lock_file = handle

    def _refusal(self, old: dict[str, Any], stale: list[str], trials: list[Trial]) -> str:
        entry = next((t for t in old.get("trials", []) if t["id"] == stale[0]), {"id": stale[0], "index": None})
        new = next((t for t in trials if t.index == entry["index"]), None)
        what = f"trial {entry['index']} ({entry['id']})"
        if new is None:
            change = "the new spec has no such trial"
        else:
            old_config = self.out / "trials" / entry["id"] / "config.yaml"
            if old_config.exists():  # written by the worker: compare whole configs
                before, after = _flatten(yaml.safe_load(old_config.read_text())), _flatten(new.config)
            else:
                before, after = entry.get("params", {}), new.params
            diffs = [f"{k}: {before.get(k)!r} -> {after.get(k)!r}" for k in sorted(set(before) | set(after))
                     if before.get(k) != after.get(k)]
            if entry.get("seed") != new.seed:
                diffs.append(f"seed: {entry.get('seed')} -> {new.seed}")
            change = "; ".join(diffs[:DIFFS_SHOWN]) or "the script file or the timeout changed"
        return (f"{self.out}: holds {len(stale)} finished trial(s) that this spec would not produce "
                f"(e.g. {what}: {change}); use another --out, or delete {self.out} to start over")


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: data}


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
