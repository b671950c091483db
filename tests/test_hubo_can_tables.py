"""Board tables: they match the platforms, and rad <-> counts is exact on integers."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conductor.runtime import load_platform
from conductor_drivers.hubo_can.codec import INT16_MAX, SM24_MAX
from conductor_drivers.hubo_can.tables import board_table
from conductor_platforms.hubo_can_boards import DRC_HUBO, HUBO2, TABLES, HuboCanTable, JointChannel, MotorBoard

LIMB = ("HY", "HR", "HP", "KN", "AP", "AR", "SP", "SR", "SY", "EB", "WY", "WP")
HUBO2_JOINTS = {f"{s}{j}" for s in "LR" for j in LIMB}
HUBO2_JOINTS |= {"WST", "NKY", "NK1", "NK2"} | {f"{s}F{i}" for s in "LR" for i in range(1, 6)}
DRC_JOINTS = {f"{s}{j}" for s in "LR" for j in (*LIMB, "WR")}
DRC_JOINTS |= {"WST"}


def test_joint_sets():
    assert {j.joint for j in HUBO2.joints} == HUBO2_JOINTS and len(HUBO2.joints) == 38
    assert {j.joint for j in DRC_HUBO.joints} == DRC_JOINTS and len(DRC_HUBO.joints) == 27


@pytest.mark.parametrize("name", sorted(TABLES))
def test_table_matches_platform(name):
    platform = load_platform(name)
    table = board_table(platform)
    assert {j.joint for j in table.joints} == set(platform.joint_names)
    declared = {s.name for s in platform.sensors if s.kind in ("ft", "imu")}
    assert declared <= {s.sensor for s in table.sensors}


def test_buses_and_boards():
    lower = {b.name for b in HUBO2.boards if b.bus == 0}
    assert lower == {f"JMC{i}" for i in range(8)} | {"EJMC3"}
    for table in TABLES.values():
        for j in table.joints:
            bus = table.board(j.board).bus
            leg_or_waist = j.joint[1:] in ("HY", "HR", "HP", "KN", "AP", "AR") or j.joint == "WST"
            assert bus == (0 if leg_or_waist else 1), j.joint
        buses = {s.sensor: s.bus for s in table.sensors}
        assert buses == {"rfoot": 0, "lfoot": 0, "pelvis": 0, "rwrist": 1, "lwrist": 1}
    assert HUBO2.board("EJMC4").kind == "5ch" and DRC_HUBO.board("EJMC4").kind == "3ch"
    assert DRC_HUBO.sensor("rfoot").sign_x == -1 and HUBO2.sensor("rfoot").sign_x == 1


@pytest.mark.parametrize("name", sorted(TABLES))
def test_joint_ranges_fit_the_wire(name):
    platform = load_platform(name)
    table = TABLES[name]
    for joint in platform.joints:
        channel = table.joint(joint.name)
        limit = SM24_MAX if table.board(channel.board).kind == "2ch" else INT16_MAX
        for q in (joint.lower, joint.upper):
            assert abs(channel.to_counts(q)) <= limit, (joint.name, q)


@settings(max_examples=300, deadline=None)
@given(index=st.integers(0, len(HUBO2.joints) + len(DRC_HUBO.joints) - 1), rad=st.floats(-3.2, 3.2))
def test_rad_counts_round_trip_is_stable(index, rad):
    joint = (HUBO2.joints + DRC_HUBO.joints)[index]
    counts = joint.to_counts(rad)
    assert isinstance(counts, int)
    back = joint.to_rad(counts)
    assert joint.to_counts(back) == counts
    assert abs(back - rad) <= 0.5 / joint.counts_per_rad + 1e-12


@given(counts=st.integers(-SM24_MAX, SM24_MAX))
def test_counts_rad_counts_exact(counts):
    for joint in (HUBO2.joint("LHR"), DRC_HUBO.joint("RKN"), DRC_HUBO.joint("LWR"), HUBO2.joint("RF3")):
        assert joint.to_counts(joint.to_rad(counts)) == counts


def test_sign_flips_direction():
    plus = JointChannel("X", "B", 0, 10, 25, 100, 4000)
    minus = JointChannel("X", "B", 0, 10, 25, 100, 4000, sign=-1)
    assert minus.to_counts(0.3) == -plus.to_counts(0.3)
    assert minus.to_rad(minus.to_counts(0.3)) == pytest.approx(0.3, abs=1e-5)
    assert plus.counts_per_rad == pytest.approx(25 / 10 * 100 * 4000 / (2 * math.pi))


def test_table_validation():
    board = MotorBoard("B", 1, 0, "2ch")
    with pytest.raises(ValueError, match="channel 2 not on 2ch board B"):
        HuboCanTable("r", (board,), (JointChannel("X", "B", 2, 1, 1, 1, 1),), ())
    with pytest.raises(ValueError, match="two joints on B channel 0"):
        HuboCanTable("r", (board,), (JointChannel("X", "B", 0, 1, 1, 1, 1), JointChannel("Y", "B", 0, 1, 1, 1, 1)), ())
    with pytest.raises(ValueError, match="unknown board 'C'"):
        HuboCanTable("r", (board,), (JointChannel("X", "C", 0, 1, 1, 1, 1),), ())
    with pytest.raises(ValueError, match="sign"):
        JointChannel("X", "B", 0, 1, 1, 1, 1, sign=0)
