"""Campaigns: many seeded runs of one script, on local workers or an existing Dask cluster.

``conductor campaign SPEC.yaml`` (docs/campaigns.md). One concept per module, in the order a campaign uses them:

- :mod:`.spec` — the typed spec (base run, grid, random draws, seeds, success, plot) and its validation
- :mod:`.paths` — config paths as ``--set`` writes them, plus list indices (``world.pushes[0].force``)
- :mod:`.trials` — the spec's trials: resolved configs, seeds, digests
- :mod:`.store` — the output directory: manifest, one directory per trial, resume and refusal
- :mod:`.engine` — Dask distributed: an embedded loopback cluster or an existing one
- :mod:`.launcher` — the worker side: one trial in a fresh process, its outcome and reason
- :mod:`.forkserver` — the preloaded process that forks each trial
- :mod:`.results` — the results table, success, the headline per swept value, the console table
- :mod:`.plot` — the headline PNG and ``campaign.rrd``
- :mod:`.progress` — the progress bar
- :mod:`.runner` — the whole campaign, signals included; :mod:`.cli` — the subcommand
"""
