"""``MujocoWorld.truth`` reads the contacts from MuJoCo's arrays at once; it must give, bit for bit,
what one contact at a time gives (the lockstep logs depend on it, ``docs/performance.md``)."""

from __future__ import annotations

import mujoco
import numpy as np

from conductor.runtime import load_platform
from conductor.world import World
from conductor_drivers.sim.base_world import center_of_pressure
from conductor_drivers.sim.mujoco_world import MujocoWorld


def one_contact_at_a_time(world: MujocoWorld) -> tuple[np.ndarray, np.ndarray]:
    """(ZMP, per-foot vertical force) from ``d.contact[i]`` and ``mj_contactForce`` per contact."""
    m, d = world.model, world.data
    points, normals, vertical, force = [], [], np.zeros(2), np.zeros(6)
    for i in range(d.ncon):
        contact = d.contact[i]
        body1, body2 = m.geom_bodyid[contact.geom[0]], m.geom_bodyid[contact.geom[1]]
        if (body1 == 0) == (body2 == 0):
            continue
        mujoco.mj_contactForce(m, d, i, force)
        on_robot = contact.frame.reshape(3, 3).T @ force[:3] * (1.0 if body1 == 0 else -1.0)
        points.append(contact.pos.copy())
        normals.append(force[0])
        foot = world._foot_of_body[body2 if body1 == 0 else body1]
        if foot >= 0:
            vertical[foot] += on_robot[2]
    return center_of_pressure(np.reshape(points, (-1, 3)), np.asarray(normals)), vertical


def test_truth_contacts_match_a_per_contact_reading_bit_for_bit():
    platform = load_platform("mini_hubo")
    world = MujocoWorld(platform, World(self_collision=True))
    home = np.array(platform.home_pose())
    contacts = set()
    for tick in range(150):  # stand, then swing every joint: contacts come and go
        world.set_targets(home + 0.2 * np.sin(tick / 15 + np.arange(len(home))) * (tick > 40))
        world.advance(0.005)
        zmp, vertical = one_contact_at_a_time(world)
        truth = world.truth()
        assert truth.zmp.tobytes() == zmp.tobytes(), f"tick {tick}"
        assert np.array(truth.foot_contact).tobytes() == vertical.tobytes(), f"tick {tick}"
        contacts.add(world.data.ncon)
    assert len(contacts) > 2  # the contact set changed along the way
