"""The command line users read: help for every command, version, plugin descriptions, honest messages."""

from __future__ import annotations

import argparse
import re
import textwrap

import pytest

from conductor import __version__, registry
from conductor.cli import SUBCOMMANDS, main, parser
from conductor.config import DriverConfig, LoopConfig, RunConfig, SafetyConfig
from conductor.runtime import run
from conductor.timing import MAX_OVERRUN_SHARE, MIN_RATE_SHARE, slow_loop_warning

TOY = """
platform: toy_arm
driver:
  name: toy_kinematic
loop:
  rate: 100
  clock: {clock}
safety:
  ramp_time: 0.0
record:
  parquet: {parquet}
  rerun: {rerun}
"""


def toy_files(tmp_path, script: str, clock: str = "lockstep", parquet: bool = True, rerun: bool = True):
    config = tmp_path / "toy.yaml"
    config.write_text(TOY.format(clock=clock, parquet=str(parquet).lower(), rerun=str(rerun).lower()))
    path = tmp_path / "script.py"
    path.write_text(textwrap.dedent(script))
    return str(config), str(path)


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"conductor {__version__}"


def test_every_subcommand_and_argument_has_help():
    sub = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    helps = {choice.dest: choice.help for choice in sub._choices_actions}
    assert sorted(helps) == sorted(c.name for c in SUBCOMMANDS)
    assert {"check", "run", "estop", "emulate", "platforms"} <= set(helps)
    for name, command in sub.choices.items():
        assert helps[name] and command.description, name
        for action in command._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help, f"conductor {name} {action.dest} has no help text"


@pytest.mark.parametrize("kind", list(registry.GROUPS))
def test_plugin_descriptions_are_whole_sentences_from_docstrings(kind):
    rows = registry.describe(kind)
    assert rows
    for name, _source, text in rows:
        assert text and not text.startswith("(failed"), (name, text)
        assert "module docstring" not in text and "TODO" not in text and "``" not in text, (name, text)
        assert not re.search(r"\b(a|an|the|or|and|of|to)$", text), f"{name}: cut mid-sentence: {text!r}"


FINITE = """
from conductor.algorithm import Algorithm

class Reach(Algorithm):
    name = "reach"
    writes = ("joint.J1.ref",)
    finite = True
    def step(self, state):
        self.t = state["time"]
        state["joint.J1.ref"] = 0.1
    def done(self):
        return getattr(self, "t", 0.0) >= 0.29
    def expected_duration(self):
        return 0.3

def build(ctx):
    ctx.add(Reach(ctx.platform))
"""


def test_the_progress_line_counts_to_the_scripts_expected_duration(toy_plugin, tmp_path, capsys):
    config, script = toy_files(tmp_path, FINITE)
    assert main(["run", config, script, "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert re.search(r"t=\s*0\.30/0\.3 s", err), err
    assert "/600.0" not in err


def test_messages_name_only_what_was_written(toy_plugin, tmp_path, capsys):
    config, script = toy_files(tmp_path, "def build(ctx):\n    ctx.add('toy_wave')\n    ctx.duration = 0.2\n",
                               parquet=False, rerun=False)
    assert main(["run", config, script, "--out", str(tmp_path / "out"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'out' / 'summary.json'}\n" in out
    assert "run.rrd" not in out and "log" not in out.split("wrote")[-1]


INTERRUPT_AT_START = """
from conductor.algorithm import Algorithm

class Quit(Algorithm):
    name = "quit"
    def start(self, state):
        raise KeyboardInterrupt
    def step(self, state):
        pass

def build(ctx):
    ctx.add(Quit(ctx.platform))
    ctx.duration = 1.0
"""


def test_an_interrupted_run_reports_no_figures_it_does_not_have(toy_plugin, tmp_path, capsys):
    config, script = toy_files(tmp_path, INTERRUPT_AT_START)
    assert main(["run", config, script, "--out", str(tmp_path / "out"), "--quiet"]) == 130
    out = capsys.readouterr().out
    assert "outcome: interrupted" in out and "None" not in out and "real-time" not in out


SLOW = """
import time
from conductor.algorithm import Algorithm

class Slow(Algorithm):
    name = "slow"
    def step(self, state):
        time.sleep(0.025)  # 2.5 periods at 100 Hz: the loop cannot keep its rate on any machine

def build(ctx):
    ctx.add(Slow(ctx.platform))
    ctx.duration = 0.3
"""


def toy_config(clock: str) -> RunConfig:
    return RunConfig(platform="toy_arm", driver=DriverConfig(name="toy_kinematic"),
                     loop=LoopConfig(rate=100.0, clock=clock), safety=SafetyConfig(ramp_time=0.0))


def test_a_wall_clock_run_below_its_rate_warns_but_completes(toy_plugin, tmp_path, capsys):
    _, script = toy_files(tmp_path, SLOW)
    result = run(toy_config("wall"), script, tmp_path / "wall")
    assert result.ok and result.exit_status == 0
    loop = result.summary["loop"]
    assert loop["rate_share"] < MIN_RATE_SHARE and loop["overrun_share"] > MAX_OVERRUN_SHARE
    assert result.summary["timing_warning"].startswith(f"the loop ran at {loop['achieved_rate_hz']} Hz of its 100.0 Hz")
    lockstep = run(toy_config("lockstep"), script, tmp_path / "lockstep")
    assert lockstep.ok and lockstep.summary["timing_warning"] is None  # simulated time: no rate to miss


@pytest.mark.parametrize("share, overruns, warns", [
    (0.96, 0.0, False), (0.94, 0.0, True), (0.99, 0.011, True), (0.99, 0.01, False), (None, None, False),
])
def test_slow_loop_threshold(share, overruns, warns):
    loop = {"rate_share": share, "overrun_share": overruns, "achieved_rate_hz": 1, "target_rate_hz": 1}
    assert (slow_loop_warning(loop) is not None) == warns
