"""The world's disturbances and realism in both simulators: pushes, payloads, self-collision, actuators,
terrain, and the simulator drivers' sensor models, each checked on a measured outcome."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_sim_drivers import DRIVERS
from test_sim_worlds import PLATFORMS

from conductor.cli import main
from conductor.disturbances import Actuators, Payload, Push, RandomPushes
from conductor.driver import DriverContext
from conductor.state import Schema, State
from conductor.world import Box, Rough, Terrain, World
from conductor_drivers.sim.actuators import actuator_gains
from conductor_drivers.sim.gains import PdController
from conductor_drivers.sim.mujoco_world import MujocoWorld
from conductor_drivers.sim.pybullet_world import PybulletWorld

SIMULATORS = {"mujoco": MujocoWorld, "pybullet": PybulletWorld}
MINI = PLATFORMS["mini_hubo"]
ROOT = Path(__file__).resolve().parents[1]


def self_contacts(world) -> set[tuple[str, str]]:
    """Pairs of robot links in contact with each other now."""
    if isinstance(world, MujocoWorld):
        m, d = world.model, world.data
        out = set()
        for i in range(d.ncon):
            b1, b2 = m.geom_bodyid[d.contact[i].geom[0]], m.geom_bodyid[d.contact[i].geom[1]]
            if b1 and b2:
                out.add((m.body(b1).name, m.body(b2).name))
        return out
    import pybullet as p

    p.performCollisionDetection(physicsClientId=world.client)
    names = {v: k for k, v in world._link.items()}
    points = p.getContactPoints(bodyA=world.robot, bodyB=world.robot, physicsClientId=world.client)
    return {(names[c[3]], names[c[4]]) for c in points}


@pytest.mark.parametrize("simulator", SIMULATORS)
@pytest.mark.parametrize("name", sorted(PLATFORMS))
def test_self_collision_finds_no_pair_in_the_home_pose(simulator, name):
    world = SIMULATORS[simulator](PLATFORMS[name], World(self_collision=True))
    try:
        assert self_contacts(world) == set()
    finally:
        world.close()


def posed(world, pose: np.ndarray) -> None:
    """Put the robot in ``pose`` [rad] without stepping."""
    if isinstance(world, MujocoWorld):
        import mujoco

        world.data.qpos[world._qadr] = pose
        mujoco.mj_forward(world.model, world.data)
    else:
        import pybullet as p

        for joint, q in zip(world._joints, pose):
            p.resetJointState(world.robot, joint, q, physicsClientId=world.client)


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_a_thigh_raised_and_rolled_does_not_touch_the_pelvis(simulator):
    """Mini-Hubo's stairs plan lifts a knee to hip pitch -1.3 rad with hip roll 0.35 rad: no self-contact."""
    pose = np.array(MINI.home_pose())
    for joint, q in (("LHP", -1.3), ("LHR", 0.35), ("LKN", 2.0)):
        pose[MINI.joint_names.index(joint)] = q
    world = SIMULATORS[simulator](MINI, World(self_collision=True))
    try:
        posed(world, pose)
        assert self_contacts(world) == set()
    finally:
        world.close()


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_self_collision_is_active_when_on_and_absent_when_off(simulator):
    """Legs crossed by the hip rolls: the thighs/shins touch with self-collision on, never with it off."""
    pose = np.array(MINI.home_pose())
    pose[MINI.joint_names.index("LHR")] = -0.35
    pose[MINI.joint_names.index("RHR")] = 0.35
    found = {}
    for on in (True, False):
        world = SIMULATORS[simulator](MINI, World(self_collision=on))
        try:
            posed(world, pose)
            found[on] = self_contacts(world)
        finally:
            world.close()
    assert any("thigh" in a or "shin" in a for pair in found[True] for a in pair), found[True]
    assert found[False] == set()
    assert World().self_collision  # the default


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_push_impulse_and_momentum_match_the_configured_velocity_change(simulator):
    """A 0.2 m/s forward velocity change over 0.05 s on the pelvis of the standing Mini-Hubo: the
    applied impulse is m·Δv, and the true CoM velocity right after points forward."""
    dv = 0.2
    world = SIMULATORS[simulator](MINI, World(pushes=[Push(time=0.5, velocity_change=[dv, 0.0, 0.0], duration=0.05)]))
    try:
        world.advance(0.5)
        assert world.truth().push_impulse == 0.0
        world.advance(0.05)
        truth = world.truth()
    finally:
        world.close()
    assert truth.push_impulse == pytest.approx(world.mass * dv, rel=0.03)
    vx, vy, _ = truth.com_velocity
    assert vx > 0.3 * dv and abs(vy) < 0.1 * vx  # the stance legs take some of it; none goes sideways


def test_random_pushes_are_seeded():
    a = RandomPushes(count=5, seed=3, jitter=0.2).pushes()
    assert a == RandomPushes(count=5, seed=3, jitter=0.2).pushes()
    assert a != RandomPushes(count=5, seed=4, jitter=0.2).pushes()
    speeds = [np.hypot(*p.velocity_change[:2]) for p in a]
    assert all(0.1 <= s <= 0.3 for s in speeds)


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_payload_adds_its_weight_to_the_feet_and_moves_the_com(simulator):
    """0.5 kg 6 cm ahead of the torso: the F/T carry the extra weight, the true CoM moves by m·d/M."""
    payload = Payload(body="torso", mass=0.5, offset=[0.06, 0.0, 0.05], size=[0.04, 0.04, 0.04])
    bare, loaded = (SIMULATORS[simulator](MINI, World(payloads=extra)) for extra in ([], [payload]))
    try:
        for w in (bare, loaded):
            w.advance(1.0)
        weight = sum(loaded.wrench(f.ft_sensor)[2] - bare.wrench(f.ft_sensor)[2] for f in MINI.feet)
        shift = loaded.truth().com[0] - bare.truth().com[0]
        assert loaded.mass == pytest.approx(bare.mass + 0.5)
    finally:
        bare.close()
        loaded.close()
    assert weight == pytest.approx(0.5 * 9.81, rel=0.05)
    assert shift == pytest.approx(0.5 * 0.06 / loaded.mass, rel=0.25)  # the legs lean a little under it


def test_realistic_gains_follow_the_servo_settings():
    """RX-28: 2.8 N·m over the compliance slope (32 × 300/1024°); XM430: 4.1 N·m at full PWM (885 / 6.25 pulses)."""
    rx = actuator_gains(MINI, Actuators(model="realistic"))
    xm = actuator_gains(MINI, Actuators(model="realistic", variant="xm430"))
    assert rx.kp == pytest.approx(17.1, abs=0.1)
    assert xm.kp == pytest.approx(18.9, abs=0.1)
    assert actuator_gains(MINI, Actuators()).kp == pytest.approx(56.0, abs=0.1)
    drc = actuator_gains(PLATFORMS["drc_hubo"], Actuators(model="realistic"))
    assert drc.kp.max() == pytest.approx(100 * drc.torque_limit.max())
    # The torque–speed line: full error, at the no-load speed the motor gives nothing.
    pd = PdController(rx, np.zeros(len(MINI.joints)))
    no_load = rx.torque_limit / rx.motor_damping
    assert np.allclose(pd.torque(np.full(len(MINI.joints), -1.0), no_load), 0.0, atol=1e-9)
    assert np.allclose(pd.torque(np.full(len(MINI.joints), -1.0), np.zeros(len(MINI.joints))), rx.torque_limit)
    # Within the compliance margin no torque; friction opposes the motion.
    inside = np.full(len(MINI.joints), -0.5 * rx.dead_band[0])
    assert np.allclose(pd.torque(inside, np.zeros(len(MINI.joints))), 0.0)
    rough = PdController(actuator_gains(MINI, Actuators(model="realistic", coulomb=0.02, viscous=0.1)),
                         np.zeros(len(MINI.joints)))
    moving = np.full(len(MINI.joints), 0.5)
    extra = rough.torque(inside, moving) - pd.torque(inside, moving)
    assert np.allclose(extra, -(0.02 * rx.torque_limit * np.tanh(0.5 / 0.01) + 0.1 * 0.5))


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_rx28_stiffness_sags_the_standing_knees_more(simulator):
    """Standing on RX-28 compliance (17.1 N·m/rad and a 1-unit margin), the knees give the margin plus
    56/17.1 times the ideal PD's give under the same load."""
    sag = {}
    for model in ("ideal", "realistic"):
        world = SIMULATORS[simulator](MINI, World(actuators=Actuators(model=model)))
        try:
            world.advance(1.5)
            q = world.joint_state()[0]
        finally:
            world.close()
        knees = [MINI.joint_names.index(j) for j in ("LKN", "RKN")]
        sag[model] = np.abs(q[knees] - np.array(MINI.home_pose())[knees]).mean()
    margin = actuator_gains(MINI, Actuators(model="realistic")).dead_band[0]
    assert sag["realistic"] == pytest.approx(margin + 56.0 / 17.1 * sag["ideal"], rel=0.25)  # PyBullet +17 %


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_terrain_heights_agree_with_the_simulated_ground(simulator):
    """Rough ground and a plate: :meth:`Terrain.height_at` equals a ray onto the simulated surface."""
    terrains = [Terrain(kind="rough", rough=Rough(height=0.02, tile=0.05, start_x=0.2, length=0.5, width=0.4, seed=7)),
                Terrain(kind="boxes", boxes=[Box(x=0.3, y=-0.05, length=0.2, width=0.1, height=0.0127)])]
    rng = np.random.default_rng(0)
    for terrain in terrains:
        world = SIMULATORS[simulator](MINI, World(terrain=terrain))
        try:
            for x, y in rng.uniform([0.21, -0.19], [0.69, 0.19], size=(20, 2)):
                # away from tile edges, where a ray may see the neighbour
                if min(abs((x - 0.2) % 0.05 - 0.025), abs((y + 0.2) % 0.05 - 0.025)) > 0.022:
                    continue
                assert world.ground_height(x, y) == pytest.approx(terrain.height_at(x, y), abs=1e-6)
        finally:
            world.close()
    assert Rough(seed=1).heights().max() <= 0.01 and not np.array_equal(Rough(seed=1).heights(), Rough().heights())


@pytest.fixture(params=list(DRIVERS))
def driver_pair(request):
    """An ideal and a modelled driver of the same simulator, stepped in lockstep on the same commands."""
    made = []

    def make(sensors: dict):
        ctx = DriverContext(period=1.0 / MINI.control_rate, lockstep=True)
        cls = DRIVERS[request.param]
        from conductor.typed import from_data

        pair = [cls(MINI, from_data(cls.Options, opts), ctx) for opts in ({}, {"sensors": sensors})]
        made.extend(pair)
        return pair

    yield make
    for driver in made:
        driver.close()


def readings(driver, ticks: int) -> dict[str, np.ndarray]:
    state = State(Schema.for_platform(driver.platform, driver.extra_variables()))
    driver.configure()
    driver.activate()
    state.assign("joint.*.cmd", driver.platform.home_pose())
    out = {"q": [], "gx": [], "fz": []}
    for _ in range(ticks):
        driver.read(state)
        out["q"].append(state["joint.LKN.pos"])
        out["gx"].append(state["imu.pelvis.wx"])
        out["fz"].append(state["ft.lfoot.fz"])
        driver.write(state)
    return {k: np.array(v) for k, v in out.items()}


def test_sensor_noise_bias_quantisation_and_latency_are_as_configured(driver_pair):
    """Against an ideal twin (same physics, the commands do not read the sensors): the gyro error has the
    configured mean and std, the F/T reads in steps of its resolution, the encoders lag 3 ticks."""
    ideal, modelled = driver_pair({"seed": 5, "imu": {"gyro": {"noise_std": 0.02, "bias": 0.01}},
                                   "ft": {"force": {"resolution": 0.5}}, "encoders": {"latency_ticks": 3}})
    a, b = readings(ideal, 400), readings(modelled, 400)
    error = b["gx"] - a["gx"]
    assert np.mean(error) == pytest.approx(0.01, abs=0.003)
    assert np.std(error) == pytest.approx(0.02, rel=0.1)
    assert np.allclose(b["fz"] / 0.5, np.round(b["fz"] / 0.5)) and np.max(np.abs(b["fz"] - a["fz"])) <= 0.25 + 1e-9
    lags = [np.max(np.abs(b["q"][k:] - a["q"][: len(a["q"]) - k])) for k in range(6)]
    assert int(np.argmin(lags)) == 3 and lags[3] == 0.0


def test_standing_push_is_reported_and_survived_or_not(tmp_path):
    """Through the walking script standing still (0 steps): a small push is survived, a large one is not,
    and summary.json reports the push and its impulse."""
    out = {}
    for name, dv in (("small", 0.05), ("large", 1.5)):
        args = ["run", str(ROOT / "configs" / "mini_hubo_mujoco.yaml"), str(ROOT / "scripts" / "walk.py"),
                "--out", str(tmp_path / name), "--quiet", "--set", "record.rerun=false", "--set", "script.steps=0",
                "--set", "script.stand_before=2.0", "--set", "script.stand_after=1.5",
                "--set", f"world.pushes=[{{time: 2.0, velocity_change: [0, {dv}, 0], duration: 0.1}}]"]
        assert main(args) in (0, 1)
        out[name] = json.loads((tmp_path / name / "summary.json").read_text())["script"]
    small, large = out["small"], out["large"]
    assert small["pushes_applied"] == 1 and small["pushes_scheduled"] == 1
    assert small["push_impulse_Ns"] == pytest.approx(MINI.mass * 0.05, rel=0.05)
    assert small["survived"] and not large["survived"] and large["fell"]
