"""PyBullet payload bodies and whole-body momentum, a part of :class:`~.pybullet_world.PybulletWorld`.

A payload is a box body of its own, fixed to its link by a constraint and filtered out of
every collision. The CoM, its velocity and the angular momentum about it sum every rigid
body: the robot's links and the payloads.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from conductor.rotations import quat_to_matrix, wxyz_from_xyzw

#: Force bound of the constraint that fixes a payload to its link [N].
PAYLOAD_CONSTRAINT_FORCE = 1e5


class PybulletBodies:
    """Payloads and momentum of a PyBullet world (needs its client, robot, links, masses and inertias)."""

    def _add_payload(self, payload) -> int:
        """A payload box fixed to its link; it collides with nothing."""
        half = [0.5 * v for v in payload.size]
        shape = self._call(p.createCollisionShape, p.GEOM_BOX, halfExtents=half)
        visual = self._call(p.createVisualShape, p.GEOM_BOX, halfExtents=half, rgbaColor=[0.8, 0.2, 0.1, 1.0])
        link = self._link_index(payload.body)
        link_pos, link_quat = self._link_frame(link)
        rot = quat_to_matrix(link_quat)
        center = link_pos + rot @ np.array(payload.offset)
        w, x, y, z = link_quat
        body = self._call(p.createMultiBody, payload.mass, shape, visual, center.tolist(), baseOrientation=[x, y, z, w])
        self._call(p.setCollisionFilterGroupMask, body, -1, 0, 0)
        # Constraint frames are in the parent's centre-of-mass frame.
        inertial_pos, inertial_orn = self._call(p.getDynamicsInfo, self.robot, link)[3:5]
        inv_pos, inv_orn = p.invertTransform(inertial_pos, inertial_orn)
        frame_pos, frame_orn = p.multiplyTransforms(inv_pos, inv_orn, payload.offset, [0, 0, 0, 1])
        constraint = self._call(p.createConstraint, self.robot, link, body, -1, p.JOINT_FIXED, [0, 0, 0],
                                frame_pos, [0, 0, 0], parentFrameOrientation=frame_orn)
        self._call(p.changeConstraint, constraint, maxForce=PAYLOAD_CONSTRAINT_FORCE)
        return body

    def _bodies(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every rigid body (robot links, payloads): masses [kg], principal inertias [kg·m²], centre-of-mass
        positions [m], inertial-frame orientations (x, y, z, w), linear and angular velocities."""
        base_pos, base_orn = self._call(p.getBasePositionAndOrientation, self.robot)
        base_lin, base_ang = self._call(p.getBaseVelocity, self.robot)
        rows = [(base_pos, base_orn, base_lin, base_ang)]
        for s in self._call(p.getLinkStates, self.robot, self._all_links, computeLinkVelocity=True,
                            computeForwardKinematics=True):
            rows.append((s[0], s[1], s[6], s[7]))
        inertias = [self._inertias]
        for body, payload in zip(self._payloads, self.world.payloads):
            pos, orn = self._call(p.getBasePositionAndOrientation, body)
            rows.append((pos, orn, *self._call(p.getBaseVelocity, body)))
            inertias.append(payload.inertia()[None, :])
        pos, orn, lin, ang = (np.array(column, dtype=float) for column in zip(*rows))
        return np.concatenate([self._masses, self._payload_masses]), np.vstack(inertias), pos, orn, lin, ang

    def _com(self) -> np.ndarray:
        masses, _, centers, _, _, _ = self._bodies()
        return masses @ centers / self.mass

    def _momentum(self) -> dict[str, np.ndarray]:
        """CoM velocity and angular momentum about the CoM of robot and payloads (:class:`Truth` fields)."""
        masses, inertias, centers, orns, linear, angular = self._bodies()
        com = masses @ centers / self.mass
        velocity = masses @ linear / self.mass
        spin = np.zeros(3)
        for m, inertia, c, orn, v, w in zip(masses, inertias, centers, orns, linear, angular):
            rot = quat_to_matrix(wxyz_from_xyzw(orn))
            spin += m * np.cross(c - com, v - velocity) + rot @ (inertia * (rot.T @ w))
        return {"com_velocity": velocity, "angular_momentum": spin}
