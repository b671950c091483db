"""Obstacle detection on rendered images: boxes at known places found where they stand, in both simulators.

Mini-Hubo stands at the start of seeded obstacle fields (``world.terrain.kind: field``);
its head camera's image is searched with the colour rule, the blobs' floor contacts are
back-projected with the camera pose of forward kinematics, and compared with the boxes
the world was built from.
"""

from __future__ import annotations

import numpy as np
import pytest
from camera_views import head_view
from test_sim_worlds import SIMULATORS

from conductor.obstacle_field import ObstacleField
from conductor.world import Terrain
from conductor_algorithms.vision.camera_model import ground_points, project
from conductor_algorithms.vision.detect import ColourRule, detect, obstacle_mask
from conductor_algorithms.vision.obstacle_map import MapParams, ObstacleMap, floor_contacts

#: A floor contact must lie this close to the outline of a box [m].
CONTACT_TOLERANCE = 0.01
#: Seeds of the fields looked at.
SEEDS = (0, 1, 2)


def edge_distance(points: np.ndarray, boxes) -> np.ndarray:
    """Distance of floor points (N, 2) to the nearest box outline (inside or out) [m]."""
    out = np.full(len(points), np.inf)
    for b in boxes:
        d = np.abs(points - (b.x, b.y)) - (b.length / 2, b.width / 2)
        outside = np.hypot(np.maximum(d[:, 0], 0), np.maximum(d[:, 1], 0))
        inside = np.minimum(-d[:, 0], -d[:, 1])
        out = np.minimum(out, np.where((d[:, 0] < 0) & (d[:, 1] < 0), inside, outside))
    return out


@pytest.fixture(scope="module", params=[(s, seed) for s in SIMULATORS for seed in SEEDS],
                ids=[f"{s}-field{seed}" for s in SIMULATORS for seed in SEEDS])
def view(request):
    """(image, camera intrinsics, camera pose, boxes) at the start of a field."""
    simulator, seed = request.param
    terrain = Terrain(kind="field", field=ObstacleField(seed=seed))
    return (*head_view(simulator, terrain), terrain.obstacles())


def in_view(camera, pose, box) -> bool:
    """Whether all four bottom corners of ``box`` are inside the image."""
    corners = np.array([[box.x + sx * box.length / 2, box.y + sy * box.width / 2, 0.0] for sx in (-1, 1)
                        for sy in (-1, 1)])
    uv, depth = project(camera, pose, corners)
    return bool(np.all(depth > 0) and np.all((uv >= 0) & (uv < (camera.width, camera.height))))


def test_floor_contacts_lie_on_the_box_outlines(view):
    image, camera, pose, boxes = view
    blobs = detect(image, ColourRule())
    contacts = np.vstack([ground_points(camera, pose, floor_contacts(camera, pose, b.foot, 15.0))[:, :2]
                          for b in blobs])
    assert len(contacts) > 50
    distance = edge_distance(contacts, boxes)
    assert distance.max() <= CONTACT_TOLERANCE, f"worst contact {distance.max():.4f} m from a box outline"
    for b in boxes:  # every box wholly in view is found: its near edge carries contacts
        if in_view(camera, pose, b):
            near = edge_distance(contacts, [b]) <= CONTACT_TOLERANCE
            assert near.sum() >= 10, f"box at ({b.x:.2f}, {b.y:.2f}) has {near.sum()} contacts"
            nearest = contacts[near][np.argmin(contacts[near, 0])]
            assert nearest[0] == pytest.approx(b.x - b.length / 2, abs=CONTACT_TOLERANCE)  # its front face


def test_vertical_edges_are_not_taken_for_floor(view):
    image, camera, pose, boxes = view
    raw = np.vstack([ground_points(camera, pose, b.foot)[:, :2] for b in detect(image, ColourRule())])
    # unfiltered, the foot lines climb the boxes' outer vertical edges and land far behind them
    assert edge_distance(raw, boxes).max() > 5 * CONTACT_TOLERANCE


def test_one_frame_maps_the_boxes_and_nothing_else(view):
    image, camera, pose, boxes = view
    mask = obstacle_mask(image, ColourRule())
    params = MapParams()
    obstacles = ObstacleMap(params)
    obstacles.add_frame(camera, pose, detect(image, ColourRule()), mask)
    cells = obstacles.occupied_points()
    assert len(cells) > 0
    # occupied cells: on a box, or at most the assumed depth behind its seen edge (plus a cell)
    assert edge_distance(cells, boxes).max() <= params.depth + 2 * params.cell
    for b in boxes:
        if in_view(camera, pose, b):
            assert (edge_distance(cells, [b]) <= params.cell).sum() >= 5
    # away from the boxes, a cell whose floor is seen is free and one hidden behind a box is unknown
    ii, jj = (g.ravel() for g in np.indices(obstacles.shape))
    centers = obstacles.centers(ii, jj)
    uv, _ = project(camera, pose, np.column_stack([centers, np.zeros(len(centers))]))
    seen = np.all(np.isfinite(uv), axis=1) & np.all((uv >= 0) & (uv < (camera.width, camera.height)), axis=1)
    seen &= np.hypot(*(centers - pose.position[:2]).T) <= params.max_range
    seen &= edge_distance(centers, boxes) > params.depth + 2 * params.cell
    hidden = mask[uv[seen, 1].astype(int), uv[seen, 0].astype(int)]
    values = obstacles.log_odds[ii[seen], jj[seen]]
    assert (~hidden).sum() > 5000 and hidden.sum() > 50
    assert np.all(values[~hidden] == params.miss) and np.all(values[hidden] == 0.0)
