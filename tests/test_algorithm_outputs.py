"""Algorithm outputs addressed by name (style.md P10): groups resolved in bind, assigned per group."""

from __future__ import annotations

import numpy as np
import pytest

from conductor.algorithm import Algorithm
from conductor.errors import StateError
from conductor.state import Schema, State, Variable
from conductor_algorithms.walking import PLAN_OUTPUTS, Walking
from conductor_platforms import mini_hubo

PLATFORM = mini_hubo.PLATFORM


class Pair(Algorithm):
    """Writes two groups whose declared order is not the schema's."""

    name = "pair"
    writes = {"late": ("extra.b", "extra.a"), "knee": "joint.LKN.ref"}

    def outputs(self) -> list[Variable]:
        return [Variable("extra.a", "1"), Variable("extra.b", "1")]

    def step(self, state: State) -> None:
        self.output("late").write(state, (2.0, 1.0))
        self.output("knee").write(state, 0.5)


def _bound(algorithm: Algorithm) -> State:
    schema = Schema.for_platform(PLATFORM, algorithm.outputs())
    algorithm.bind(schema)
    return State(schema)


def test_each_group_lands_on_its_names_in_declared_order():
    pair = Pair(PLATFORM)
    state = _bound(pair)
    pair.step(state)
    assert (state["extra.a"], state["extra.b"], state["joint.LKN.ref"]) == (1.0, 2.0, 0.5)
    assert pair.output("late").names == ("extra.b", "extra.a")


def test_wrong_length_and_unknown_group_name_the_algorithm_and_group():
    pair = Pair(PLATFORM)
    state = _bound(pair)
    with pytest.raises(StateError, match=r"algorithm pair: output 'late' takes 2 values \(extra.b, extra.a\), got 3"):
        pair.output("late").write(state, [1.0, 2.0, 3.0])
    with pytest.raises(StateError, match=r"algorithm pair: output 'knee' takes 1 values .*, got 2"):
        pair.output("knee").write(state, np.zeros(2))
    with pytest.raises(StateError, match=r"algorithm pair: no output group 'legs' \(declared: late, knee\)"):
        pair.output("legs")
    with pytest.raises(StateError, match=r"algorithm pair: output 'late' used before bind\(\)"):
        Pair(PLATFORM).output("late")
    assert np.isnan(state["extra.a"])  # nothing written by the failed calls


def test_walking_writes_the_same_whatever_the_order_of_its_groups():
    """Declaring the groups in reverse order changes nothing a tick writes."""

    class Reversed(Walking):
        writes = dict(reversed(list(Walking.writes.items())))

    runs = []
    for cls in (Walking, Reversed):
        walking = cls(PLATFORM, {"steps": 2, "stride": 0.03})
        state = _bound(walking)
        ticks = range(0, len(walking.plan), 37)
        rows = []
        for k in ticks:
            state["time"] = k * walking.plan.dt
            walking.step(state)
            rows.append(state.values.copy())
        runs.append(np.array(rows))
    np.testing.assert_array_equal(runs[0], runs[1])
    plan, k = walking.plan, ticks[-1]
    assert [state[v.name] for v in PLAN_OUTPUTS["plan.lfoot"]] == plan.lfoot[k].tolist()
    assert [state[name] for name in Walking.writes["legs"]] == plan.joints[k].tolist()
