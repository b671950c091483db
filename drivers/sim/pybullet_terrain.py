"""PyBullet terrain bodies and their soft contact, a part of :class:`~.pybullet_world.PybulletWorld`.

Bullet's rigid contacts give a landing foot an impulse of several body weights in one
step and make a lifting foot chatter at the threshold of contact. The terrain gets a
compliance of the order of MuJoCo's default soft contact instead: standing, the robot
sinks :data:`CONTACT_SINK` (MuJoCo: 0.45 mm for DRC-Hubo; at 0.5 mm Mini-Hubo's feet
chattered, 35 touchdowns counted for 21), critically damped on its own mass, the
stiffness shared by the :data:`CONTACT_POINTS` corners of two soles. Terrain bodies carry
:data:`TERRAIN_COLLISION_GROUP`, so ground rays see nothing else.
"""

from __future__ import annotations

import math

import pybullet as p
import pybullet_data

from conductor_drivers.sim.terrain import terrain_solids

#: Collision group bit that only terrain bodies carry (rays filter on it).
TERRAIN_COLLISION_GROUP = 4
#: Height a ground ray starts from [m].
RAY_TOP = 50.0
#: Static sinkage of the standing robot into the terrain [m].
CONTACT_SINK = 0.0002
#: Contact points the standing robot's weight shares (four corners of each sole).
CONTACT_POINTS = 8


class PybulletTerrain:
    """Terrain of a PyBullet world (needs its client call, world and, to soften, its mass)."""

    def _load_terrain(self) -> None:
        """The ground plane and the terrain's solids, with the terrain's friction (``self._terrain``)."""
        terrain = self.world.terrain
        plane = self._call(p.loadURDF, f"{pybullet_data.getDataPath()}/plane.urdf", useFixedBase=True)
        self._terrain = [plane] + [self._add_solid(s) for s in terrain_solids(terrain)]
        for body in self._terrain:
            self._call(p.changeDynamics, body, -1, lateralFriction=terrain.friction)
            self._call(p.setCollisionFilterGroupMask, body, -1, 1 | TERRAIN_COLLISION_GROUP, -1)

    def _add_solid(self, solid) -> int:
        """One static box of the terrain; its body id."""
        half = solid.half_size.tolist()
        shape = self._call(p.createCollisionShape, p.GEOM_BOX, halfExtents=half)
        visual = self._call(p.createVisualShape, p.GEOM_BOX, halfExtents=half, rgbaColor=list(solid.rgba))
        w, x, y, z = solid.quaternion_wxyz()
        return self._call(
            p.createMultiBody, 0.0, shape, visual, solid.center.tolist(), baseOrientation=[x, y, z, w]
        )

    def _soften_terrain(self) -> None:
        """Terrain contact stiffness and damping from the robot's mass (see the module docstring)."""
        stiffness = self.mass * self.world.gravity / CONTACT_SINK
        damping = 2.0 * math.sqrt(stiffness * self.mass)
        for body in self._terrain:
            self._call(
                p.changeDynamics, body, -1,
                contactStiffness=stiffness / CONTACT_POINTS, contactDamping=damping / CONTACT_POINTS,
            )

    def ground_height(self, x: float, y: float) -> float:
        """Terrain height [m] under (x, y) from a downward ray that sees terrain bodies only."""
        hit = self._call(
            p.rayTestBatch, [[x, y, RAY_TOP]], [[x, y, -RAY_TOP]], collisionFilterMask=TERRAIN_COLLISION_GROUP
        )[0]
        return float(hit[3][2]) if hit[0] >= 0 else float("nan")
