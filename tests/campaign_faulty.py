"""A stand script that can fail on purpose, for campaign tests: ``script.fault`` picks how.

    none            stand like scripts/stand.py for ``script.duration`` seconds
    raise_in_build  RuntimeError in build(), before the driver is opened (bad input: exit 2, no summary.json)
    raise_mid_run   an algorithm raises after 0.1 s of run time (outcome ``error`` in summary.json)
    segfault        the interpreter crashes in build() (SIGSEGV), as a simulator's C code may
    hang            build() never returns (the campaign's timeout stops it)
"""

import ctypes
import time
from dataclasses import dataclass, field
from typing import Literal

from conductor.algorithm import Algorithm


@dataclass
class Params:
    """Faulty-stand parameters.

    Attributes:
        fault: how the trial fails (see the module docstring).
        duration: how long to stand [s].
    """

    fault: Literal["none", "raise_in_build", "raise_mid_run", "segfault", "hang"] = "none"
    duration: float = field(default=0.3, metadata={"min": 0.0, "max": 60.0})


class RaiseAfter(Algorithm):
    """Raises once run time passes ``after`` [s]."""

    name = "raise_after"

    def __init__(self, platform, after: float):
        super().__init__(platform)
        self.after = after

    def step(self, state):
        """Raise past ``after``."""
        if state["time"] >= self.after:
            raise RuntimeError("raised mid-run on purpose")


def build(ctx):
    """Stand, or fail as ``script.fault`` says."""
    params = ctx.params(Params)
    if params.fault == "raise_in_build":
        raise RuntimeError("raised in build on purpose")
    if params.fault == "segfault":
        ctypes.string_at(0)
    if params.fault == "hang":
        time.sleep(3600)
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    if params.fault == "raise_mid_run":
        ctx.add(RaiseAfter(ctx.platform, 0.1))
    ctx.duration = params.duration


def summarize(log, ctx):
    """The run's last time and the lowest base height the simulator measured."""
    out = {"final_time_s": float(log["time"].iloc[-1])}
    if "truth.base.z" in log:
        out["base_height_min_m"] = float(log["truth.base.z"].min())
    return out
