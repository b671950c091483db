"""Footstep placement: walking commands and path following to footholds on the terrain.

Thesis section 3.3 (footprints of a walk) and section 4.5 (foot placement for
path following, Eq. 4.2–4.3). A *walking frame* (x, y, yaw) at the middle of the
feet advances once per step; the swing foot lands half the foot spacing to its
side of the new frame. Forward strides alternate the feet (each lands one stride
ahead of the other); side steps and turns lead with the foot on the side of the
motion and let the other foot follow, so the feet never cross. A foot that lands
turned by ``δ`` from the other lands ``(L/2)|sin δ| + (s/2)(1 - cos δ)`` further out
(sole length ``L``, spacing ``s``) so that its heel clears the other sole. The last foot is
brought beside the other in a closing step. Foothold heights come from the
terrain (:meth:`conductor.world.Terrain.height_at`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from conductor.world import Terrain

Side = Literal["left", "right"]


@dataclass(frozen=True)
class Footstep:
    """A foothold: where a sole center lands.

    Attributes:
        side: ``"left"`` or ``"right"``.
        x: sole center x [m].
        y: sole center y [m].
        z: sole height (top of the terrain under the sole) [m].
        yaw: heading of the foot [rad].
        clearance: highest terrain under the swing path that led here (0 for the initial stance) [m].
    """

    side: Side
    x: float
    y: float
    z: float
    yaw: float
    clearance: float = 0.0


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angle wrapped to [-π, π) (by ``floor``: ``np.mod`` of floats is five times slower)."""
    a = np.asarray(a, dtype=float)
    return a - 2.0 * math.pi * np.floor((a + math.pi) / (2.0 * math.pi))


def step_increments(steps: int, stride: float, lateral: float, turn: float,
                    first: Side | None = None, step_to: bool = False) -> tuple[list[Side], np.ndarray]:
    """Swing sides and walking-frame increments for a straight, sideways or turning walk.

    Each step moves the frame ``stride`` forward. A side step or turn moves it
    ``2 lateral`` / ``2 turn`` on the steps of the leading foot and not at all on the
    follower's, so over an even number of steps the frame moves ``lateral`` and turns
    ``turn`` per step on average. With ``step_to`` the forward advance follows the same
    rule (``2 stride`` on the leader's steps, the follower lands beside it): every foot
    swings once per tread of a staircase or over an obstacle, instead of passing the other.

    Args:
        steps: number of steps (the closing step is added by :func:`place_footsteps`).
        stride: forward advance per step [m] (negative walks backward).
        lateral: sideways advance per step [m] (positive to the left).
        turn: heading change per step [rad] (positive to the left).
        first: first swing foot; by default the leading foot (left when walking straight).
        step_to: the step-to gait: the follower lands beside the leader.

    Returns:
        (sides, increments (steps, 3) of (dx, dy, dyaw) in the frame's heading).
    """
    lead: Side = "left"
    if lateral != 0.0:
        lead = "left" if lateral > 0 else "right"
    elif turn != 0.0:
        lead = "left" if turn > 0 else "right"
    start = first or lead
    sides: list[Side] = [start if k % 2 == 0 else _other(start) for k in range(steps)]
    lat_side = "left" if lateral > 0 else "right"
    turn_side = "left" if turn > 0 else "right"
    inc = np.zeros((steps, 3))
    inc[:, 0] = stride
    for k, side in enumerate(sides):
        if step_to:
            inc[k, 0] = 2.0 * stride if side == start else 0.0
        inc[k, 1] = 2.0 * lateral if side == lat_side else 0.0
        inc[k, 2] = 2.0 * turn if side == turn_side else 0.0
    return sides, inc


def follow_path(path: Sequence[Sequence[float]], start: tuple[float, float, float], max_stride: float,
                max_turn: float, first: Side = "left", min_stride: float | None = None,
                max_steps: int = 1000) -> tuple[list[Side], np.ndarray]:
    """Steps that follow a polyline path to its end, section 4.5, Eq. 4.2–4.3.

    At each step the circle of radius ``l`` (the stride, Eq. 4.2) around the
    walking frame is intersected with the path; the intersection furthest along
    the path is the next frame position and ``θ``, from ``sin θ = (h × d) / l²``
    with ``h`` the heading scaled to ``l`` and ``d`` the vector to the
    intersection (Eq. 4.3), the angle to turn. When ``|θ|`` exceeds ``max_turn``
    the robot turns in place (leading foot first) until it faces the point; when
    no intersection exists ``l`` shrinks until one does, and when ``l`` falls
    below ``min_stride`` the target is reached.

    Args:
        path: waypoints, shape (M, 2) [m], from the start towards the target.
        start: walking-frame pose (x, y, yaw) [m, m, rad].
        max_stride: largest stride ``l`` [m].
        max_turn: largest heading change of one step [rad].
        first: foot of the first step.
        min_stride: stride below which the target counts as reached (default ``max_stride / 10``).
        max_steps: safety bound on the number of steps.

    Returns:
        (sides, increments (m, 3)) as for :func:`step_increments`.
    """
    pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError(f"path: expected at least two (x, y) waypoints, got shape {pts.shape}")
    if max_stride <= 0 or max_turn <= 0:
        raise ValueError(f"follow_path: max_stride {max_stride} and max_turn {max_turn} must be positive")
    min_stride = max_stride / 10.0 if min_stride is None else min_stride
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    arc0 = np.concatenate([[0.0], np.cumsum(seg_len)])[:-1]
    x, y, yaw = start
    done = 0.0
    side = first
    sides: list[Side] = []
    incs: list[tuple[float, float, float]] = []
    while len(incs) < max_steps:
        length, hit = max_stride, None
        while length >= min_stride:
            hit = _farthest_intersection(np.array([x, y]), length, pts[:-1], seg, seg_len, arc0, done)
            if hit is not None:
                break
            length *= 0.8
        if hit is None:
            break
        arc, point = hit
        d = point - (x, y)
        h = length * np.array([math.cos(yaw), math.sin(yaw)])
        theta = math.atan2((h[0] * d[1] - h[1] * d[0]) / length**2, (h @ d) / length**2)
        if abs(theta) > max_turn:
            turn_side = "left" if theta > 0 else "right"
            inc = (0.0, 0.0, math.copysign(max_turn, theta) if side == turn_side else 0.0)
        else:
            mid = yaw + theta / 2.0
            c, s = math.cos(mid), math.sin(mid)
            inc = (c * d[0] + s * d[1], -s * d[0] + c * d[1], theta)
            done = arc
        x, y, yaw = _advance((x, y, yaw), inc)
        sides.append(side)
        incs.append(inc)
        side = _other(side)
    return sides, np.array(incs, dtype=float).reshape(-1, 3)


def place_footsteps(sides: Sequence[Side], increments: np.ndarray, spacing: float,
                    start: tuple[float, float, float] = (0.0, 0.0, 0.0), terrain: Terrain | None = None,
                    foot_length: float = 0.0, foot_width: float = 0.0) -> tuple[Footstep, Footstep, list[Footstep]]:
    """Footholds of a walk: the initial stance, each step, and the closing step.

    Args:
        sides: swing foot of each step.
        increments: walking-frame increments (dx, dy, dyaw) per step, (n, 3).
        spacing: lateral distance between the sole centers [m].
        start: initial walking-frame pose (x, y, yaw).
        terrain: ground shape; flat at z = 0 when ``None``.
        foot_length: sole length, for the terrain under the sole and the swing path [m].
        foot_width: sole width [m].

    Returns:
        (initial left, initial right, footholds of the steps in order).
    """
    if terrain is not None and terrain.kind == "flat":
        terrain = None  # the same ground, without sampling heights under every sole and swing path
    frame = start
    feet = {side: _foothold(side, frame, spacing, terrain, foot_length, foot_width) for side in ("left", "right")}
    initial = feet["left"], feet["right"]
    out: list[Footstep] = []
    for side, inc in zip(sides, np.asarray(increments, dtype=float)):
        frame = _advance(frame, tuple(inc))
        out.append(_swing_to(feet, side, frame, spacing, terrain, foot_length, foot_width))
    if out:
        closing = _other(out[-1].side)
        target = _foothold(closing, frame, spacing, terrain, foot_length, foot_width, feet[out[-1].side].yaw)
        here = feet[closing]
        if math.hypot(target.x - here.x, target.y - here.y) > 1e-9 or abs(wrap_angle(target.yaw - here.yaw)) > 1e-9:
            out.append(_swing_to(feet, closing, frame, spacing, terrain, foot_length, foot_width))
    return initial[0], initial[1], out


@dataclass(frozen=True)
class StepTable:
    """The footholds of a walk as arrays, one row per step; poses are (x, y, z, yaw).

    Attributes:
        left_swings: whether step ``k`` swings the left foot, (n,).
        left: left-foot pose before step ``k``; row ``n`` is the final pose, (n + 1, 4).
        right: right-foot pose before step ``k``, (n + 1, 4).
        clearance: highest terrain under the swing path of step ``k``, (n,) [m].
    """

    left_swings: np.ndarray
    left: np.ndarray
    right: np.ndarray
    clearance: np.ndarray

    @property
    def n(self) -> int:
        """Number of steps."""
        return len(self.left_swings)

    @property
    def support(self) -> np.ndarray:
        """Support-foot pose during step ``k``, (n, 4)."""
        ls = self.left_swings[:, None]
        return np.where(ls, self.right[:-1], self.left[:-1])

    @property
    def lift(self) -> np.ndarray:
        """Swing-foot pose at lift-off of step ``k``, (n, 4)."""
        ls = self.left_swings[:, None]
        return np.where(ls, self.left[:-1], self.right[:-1])

    @property
    def land(self) -> np.ndarray:
        """Swing-foot pose at landing of step ``k``, (n, 4)."""
        ls = self.left_swings[:, None]
        return np.where(ls, self.left[1:], self.right[1:])

    def midpoints(self) -> np.ndarray:
        """Middle of the two soles (x, y, z, yaw) before step ``k``; row ``n`` after the walk, (n + 1, 4)."""
        mid = (self.left + self.right) / 2.0
        mid[:, 3] = self.right[:, 3] + wrap_angle(self.left[:, 3] - self.right[:, 3]) / 2.0
        return mid


def step_table(initial_left: Footstep, initial_right: Footstep, footsteps: Sequence[Footstep]) -> StepTable:
    """Arrange a walk's footholds (from :func:`place_footsteps`) as a :class:`StepTable`."""
    pose = {"left": _pose(initial_left), "right": _pose(initial_right)}
    left, right = [pose["left"]], [pose["right"]]
    for step in footsteps:
        pose[step.side] = _pose(step)
        left.append(pose["left"])
        right.append(pose["right"])
    return StepTable(
        np.array([s.side == "left" for s in footsteps], dtype=bool),
        np.array(left), np.array(right),
        np.array([s.clearance for s in footsteps], dtype=float),
    )


def _pose(step: Footstep) -> tuple[float, float, float, float]:
    return (step.x, step.y, step.z, step.yaw)


def _other(side: Side) -> Side:
    return "right" if side == "left" else "left"


def _advance(frame: tuple[float, float, float], inc: tuple[float, float, float]) -> tuple[float, float, float]:
    """Frame moved by (dx, dy) in its heading halfway through the turn, then turned by dyaw."""
    x, y, yaw = frame
    dx, dy, dyaw = inc
    mid = yaw + dyaw / 2.0
    c, s = math.cos(mid), math.sin(mid)
    return x + c * dx - s * dy, y + s * dx + c * dy, float(wrap_angle(yaw + dyaw))


def _sole_points(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """Center, corners and edge midpoints of a sole, (9, 2)."""
    u = np.array([-0.5, 0.0, 0.5])
    gx, gy = np.meshgrid(u * length, u * width)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([x + c * gx.ravel() - s * gy.ravel(), y + s * gx.ravel() + c * gy.ravel()], axis=1)


def _height(terrain: Terrain, points: np.ndarray) -> float:
    return max(terrain.height_at(float(px), float(py)) for px, py in points)


def _foothold(side: Side, frame: tuple[float, float, float], spacing: float, terrain: Terrain | None,
              length: float, width: float, other_yaw: float | None = None) -> Footstep:
    x, y, yaw = frame
    half = spacing / 2.0
    if other_yaw is not None:
        delta = float(wrap_angle(yaw - other_yaw))
        half += length / 2.0 * abs(math.sin(delta)) + spacing / 2.0 * (1.0 - math.cos(delta))
    offset = half if side == "left" else -half
    fx, fy = x - math.sin(yaw) * offset, y + math.cos(yaw) * offset
    z = 0.0 if terrain is None else _height(terrain, _sole_points(fx, fy, yaw, length, width))
    return Footstep(side, fx, fy, z, yaw)


def _swing_to(feet: dict[str, Footstep], side: Side, frame: tuple[float, float, float], spacing: float,
              terrain: Terrain | None, length: float, width: float) -> Footstep:
    """Land ``side`` beside ``frame``; record the highest terrain under the sole along the way."""
    start = feet[side]
    target = _foothold(side, frame, spacing, terrain, length, width, feet[_other(side)].yaw)
    clearance = 0.0
    if terrain is not None:
        for u in np.linspace(0.0, 1.0, 17):
            px = start.x + u * (target.x - start.x)
            py = start.y + u * (target.y - start.y)
            pyaw = start.yaw + u * float(wrap_angle(target.yaw - start.yaw))
            clearance = max(clearance, _height(terrain, _sole_points(px, py, pyaw, length, width)))
    landed = Footstep(side, target.x, target.y, target.z, target.yaw, clearance)
    feet[side] = landed
    return landed


def _farthest_intersection(center: np.ndarray, radius: float, p0: np.ndarray, seg: np.ndarray,
                           seg_len: np.ndarray, arc0: np.ndarray, done: float) -> tuple[float, np.ndarray] | None:
    """Circle-path intersection furthest along the path beyond arclength ``done`` (Eq. 4.2)."""
    f = p0 - center
    a = np.einsum("ij,ij->i", seg, seg)
    b = 2.0 * np.einsum("ij,ij->i", f, seg)
    c = np.einsum("ij,ij->i", f, f) - radius * radius
    disc = b * b - 4.0 * a * c
    best: tuple[float, np.ndarray] | None = None
    for i in np.flatnonzero((disc >= 0) & (a > 0)):
        for u in ((-b[i] - math.sqrt(disc[i])) / (2 * a[i]), (-b[i] + math.sqrt(disc[i])) / (2 * a[i])):
            arc = arc0[i] + u * seg_len[i]
            if 0.0 <= u <= 1.0 and arc > done + 1e-9 and (best is None or arc > best[0]):
                best = (arc, p0[i] + u * seg[i])
    return best
