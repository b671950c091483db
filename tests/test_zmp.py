"""ZMP from F/T wrenches (Eq. 3.7, Eq. 6.11) and support-polygon geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Delaunay

from conductor_algorithms.zmp import (
    combined_zmp,
    contains,
    convex_hull,
    foot_zmp,
    in_contact,
    signed_distance,
    sole_corners,
    support_polygon,
)


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def point_force_wrench(point: np.ndarray, force: np.ndarray, ft_height: float) -> np.ndarray:
    """Wrench at the sensor origin (0, 0, ft_height) of a force applied at ``point`` of the sole."""
    arm = np.array([point[0], point[1], 0.0]) - np.array([0.0, 0.0, ft_height])
    return np.concatenate([force, np.cross(arm, force)])


def test_foot_zmp_recovers_the_pressure_point_with_shear():
    rng = np.random.default_rng(1)
    for _ in range(200):
        point = rng.uniform(-0.1, 0.1, 2)
        force = np.array([*rng.uniform(-30, 30, 2), rng.uniform(5, 400)])
        height = rng.uniform(0.0, 0.1)
        np.testing.assert_allclose(foot_zmp(point_force_wrench(point, force, height), height), point, atol=1e-12)


def test_foot_zmp_ignores_shear_only_with_the_right_height():
    wrench = point_force_wrench(np.zeros(2), np.array([20.0, -10.0, 100.0]), 0.05)
    assert np.linalg.norm(foot_zmp(wrench, 0.0)) > 0.005  # ignoring the sensor height is measurably wrong
    np.testing.assert_allclose(foot_zmp(wrench, 0.05), 0.0, atol=1e-12)


def test_foot_zmp_is_nan_without_load_and_vectorizes():
    assert np.all(np.isnan(foot_zmp(np.zeros(6), 0.05)))
    batch = np.stack([point_force_wrench(np.array([0.01 * i, -0.02]), np.array([0, 0, 50.0]), 0.04) for i in range(4)])
    out = foot_zmp(batch, 0.04)
    assert out.shape == (4, 2)
    np.testing.assert_allclose(out[:, 0], 0.01 * np.arange(4), atol=1e-12)
    assert list(in_contact(batch, 49.0)) == [True] * 4 and not in_contact(batch[0], 51.0)


def test_combined_zmp_has_zero_horizontal_moment():
    rng = np.random.default_rng(2)
    for _ in range(100):
        heights = rng.uniform(0.0, 0.1, 2)
        poses = [(rot_z(rng.uniform(-1, 1)), np.array([*rng.uniform(-0.3, 0.3, 2), 0.0])) for _ in range(2)]
        points = [rng.uniform(-0.08, 0.08, 2) for _ in range(2)]
        forces = [np.array([*rng.uniform(-20, 20, 2), rng.uniform(10, 300)]) for _ in range(2)]
        wrenches = [point_force_wrench(p, f, h) for p, f, h in zip(points, forces, heights)]
        zmp = combined_zmp(wrenches, poses, heights, threshold=5.0)
        # Eq. 6.12: about the ZMP (on the ground) the feet's reaction forces have no horizontal moment.
        moment = np.zeros(3)
        for (rot, pos), p, f in zip(poses, points, forces):
            contact = rot @ np.array([p[0], p[1], 0.0]) + pos
            moment += np.cross(contact - np.array([zmp[0], zmp[1], 0.0]), rot @ f)
        np.testing.assert_allclose(moment[:2], 0.0, atol=1e-9)


def test_combined_zmp_drops_feet_below_threshold():
    poses = [(np.eye(3), np.array([0.0, 0.1, 0.0])), (np.eye(3), np.array([0.0, -0.1, 0.0]))]
    left = point_force_wrench(np.array([0.02, 0.0]), np.array([0, 0, 300.0]), 0.05)
    right = point_force_wrench(np.array([-0.03, 0.0]), np.array([0, 0, 8.0]), 0.05)
    np.testing.assert_allclose(combined_zmp([left, right], poses, [0.05, 0.05], threshold=10.0), [0.02, 0.1])
    both = combined_zmp([left, right], poses, [0.05, 0.05], threshold=1.0)
    assert 0.09 < both[1] < 0.1  # between the feet, mostly on the loaded one
    assert np.all(np.isnan(combined_zmp([left, right], poses, [0.05, 0.05], threshold=400.0)))


def test_support_polygon_of_two_feet():
    length, width, y = 0.2, 0.1, 0.1
    feet = [(length, width, (np.eye(3), np.array([0.0, s * y, 0.0]))) for s in (1, -1)]
    poly = support_polygon(feet)
    assert len(poly) == 4
    x, yy = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(yy, -1) - np.roll(x, -1) * yy)
    assert area == pytest.approx(length * (2 * y + width))  # positive: counter-clockwise
    assert signed_distance([0.0, 0.0], poly) == pytest.approx(length / 2)
    assert signed_distance([0.0, 0.2], poly) == pytest.approx(-(0.2 - y - width / 2))
    assert signed_distance([0.2, 0.3], poly) == pytest.approx(-np.hypot(0.1, 0.15))
    assert contains(poly, [0.09, 0.14]) and not contains(poly, [0.11, 0.0])
    single = support_polygon(feet[:1])
    assert contains(single, [0.0, 0.1]) and not contains(single, [0.0, 0.0])
    assert signed_distance([0.0, 0.0], support_polygon([])) == -np.inf


def test_sole_corners_follow_the_foot_yaw():
    corners = sole_corners(0.2, 0.1, (rot_z(np.pi / 2), np.array([1.0, 2.0, 0.0])))
    np.testing.assert_allclose(corners.min(axis=0), [0.95, 1.9])
    np.testing.assert_allclose(corners.max(axis=0), [1.05, 2.1])


def test_convex_hull_contains_every_point():
    rng = np.random.default_rng(3)
    for _ in range(50):
        points = rng.normal(size=(30, 2))
        hull = convex_hull(points)
        for p in points:
            assert signed_distance(p, hull) >= -1e-12
        assert all(any(np.allclose(v, p) for p in points) for v in hull)
        edges = np.roll(hull, -1, axis=0) - hull
        turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        assert np.all(turns > 0)  # strictly convex, counter-clockwise


def test_signed_distance_matches_dense_boundary_sampling():
    rng = np.random.default_rng(4)
    hull = convex_hull(rng.normal(size=(12, 2)))
    ends = np.roll(hull, -1, axis=0)
    t = np.linspace(0, 1, 2001)[:, None, None]
    boundary = (hull + t * (ends - hull)).reshape(-1, 2)
    inside = Delaunay(hull)
    for p in rng.normal(scale=1.5, size=(100, 2)):
        d = signed_distance(p, hull)
        assert (d > 0) == (inside.find_simplex(p) >= 0)
        assert abs(d) == pytest.approx(np.min(np.linalg.norm(boundary - p, axis=1)), abs=2e-3)
