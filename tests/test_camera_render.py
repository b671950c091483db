"""Both simulators render the head camera from the platform's declaration, as the pinhole model says.

A red box at a known place in front of Mini-Hubo standing in its home pose: the box's
eight corners projected with the declared intrinsics (``CameraIntrinsics``) from the
camera pose of forward kinematics must bound the pixels the box changes (against the
same scene rendered without it) within :data:`PIXELS` on every side, in MuJoCo and in
PyBullet alike.
"""

from __future__ import annotations

import numpy as np
import pytest
from camera_views import head_view
from test_sim_worlds import SIMULATORS

from conductor.platform import CameraIntrinsics
from conductor.world import Box, Terrain
from conductor_algorithms.vision.camera_model import ground_points, nadir_point, project

#: Largest difference between a rendered box edge and the pinhole model's [px].
PIXELS = 2.0
RED = [0.9, 0.1, 0.1]
#: (x, y, length, width, height) of the boxes [m]: ahead, left near, right far.
BOXES = [(0.6, 0.05, 0.1, 0.12, 0.1), (0.45, -0.15, 0.06, 0.08, 0.12), (1.0, 0.3, 0.15, 0.1, 0.08)]


def render(simulator: str, box: Box | None):
    """The image of ``box`` (None: the floor alone), the camera's declaration and its pose."""
    return head_view(simulator, Terrain(kind="boxes", boxes=[box]) if box is not None else Terrain())


@pytest.mark.parametrize("simulator", list(SIMULATORS))
@pytest.mark.parametrize("place", BOXES, ids=["ahead", "near-right", "far-left"])
def test_box_edges_in_the_image_match_the_pinhole_model(simulator, place):
    x, y, length, width, height = place
    box = Box(x=x, y=y, length=length, width=width, height=height, color=RED)
    image, camera, pose = render(simulator, box)
    assert image.shape == (camera.height, camera.width, 3) and image.dtype == np.uint8
    corners = np.array([[x + sx * length / 2, y + sy * width / 2, z]
                        for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, height)])
    uv, depth = project(camera, pose, corners)
    assert np.all(depth > 0)
    expected = np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
    assert expected[0] > 0 and expected[1] > 0 and expected[2] < camera.width and expected[3] < camera.height
    empty, _, _ = render(simulator, None)
    rows, columns = np.nonzero(np.abs(image.astype(int) - empty).sum(axis=2) > 30)
    # pixel (i, j) covers [i, i + 1): the red pixels' outer edges bound the silhouette
    rendered = np.array([columns.min(), rows.min(), columns.max() + 1, rows.max() + 1], dtype=float)
    np.testing.assert_allclose(rendered, expected, atol=PIXELS)


def test_intrinsics_follow_from_size_and_field_of_view():
    camera = CameraIntrinsics(width=320, height=240, hfov_deg=60.0, tilt_deg=35.0)
    assert camera.fx == pytest.approx(160.0 / np.tan(np.radians(30.0)))
    assert camera.fy == camera.fx and (camera.cx, camera.cy) == (160.0, 120.0)
    assert camera.vfov_deg == pytest.approx(2.0 * np.degrees(np.arctan(120.0 / camera.fx)))
    right, down, forward = (np.array(a) for a in camera.optical_axes())
    np.testing.assert_allclose(np.cross(right, down), forward, atol=1e-12)  # right-handed
    np.testing.assert_allclose(forward, [np.cos(np.radians(35.0)), 0.0, -np.sin(np.radians(35.0))], atol=1e-12)
    with pytest.raises(ValueError, match="hfov_deg"):
        CameraIntrinsics(width=320, height=240, hfov_deg=0.0)


def test_ground_back_projection_inverts_the_projection():
    _, camera, pose = render("mujoco", None)
    floor = np.array([[0.4, 0.1, 0.0], [0.8, -0.3, 0.0], [1.5, 0.4, 0.0]])
    uv, _ = project(camera, pose, floor)
    np.testing.assert_allclose(ground_points(camera, pose, uv), floor, atol=1e-9)
    # the images of vertical lines meet at the nadir point, below the image (the camera looks down)
    nadir = nadir_point(camera, pose)
    post = project(camera, pose, np.array([[0.7, 0.2, 0.0], [0.7, 0.2, 0.1]]))[0]
    direction, to_nadir = post[1] - post[0], nadir - post[0]
    assert nadir[1] > camera.height
    assert abs(direction[0] * to_nadir[1] - direction[1] * to_nadir[0]) < 1e-6 * np.linalg.norm(to_nadir) ** 2
