"""Obstacle detection on a camera image: a colour rule, its contours and where they stand on the floor.

The thesis (section 4.6, Fig. 4.15) samples nine points of the image, three in each of
the left, center and right columns: if the colour values of all nine sum to zero there is
no obstacle and Mini-Hubo walks straight, otherwise it side-steps or turns away from the
column with the larger sum. That tells a direction, not where the obstacle is. Here the
rule is applied to every pixel and kept as geometry:

1. **Colour rule** (:class:`ColourRule`): a pixel is obstacle-coloured when its HSV hue is
   in one of ``hues`` (OpenCV hue, 0–180), its saturation at least ``min_saturation`` and
   its value at least ``min_value`` (0–255). The default is the field's red: hue within
   10 of 0 (OpenCV 0–10 and 170–180), saturation ≥ 120, value ≥ 15 (a box face turned
   away from MuJoCo's light renders as dark as (23, 3, 3)). Grey floors, white and blue
   checkers and the black background have saturation or value outside it.
2. **Contours**: the mask is opened by a 3×3 kernel (speckle), and each external contour
   (``cv2.findContours``) of at least ``min_area`` pixels is one :class:`Blob`.
3. **Foot line**: for every image column of a blob, the lowest blob pixel's bottom edge
   ``(u + 0.5, v + 1)``. An obstacle stands on the floor, so where its silhouette ends
   at the bottom is where it meets the floor (its nearest visible edge): those pixels
   back-project to the ground plane (:func:`~conductor_algorithms.vision.camera_model.ground_points`).
   Columns where the blob reaches the image's bottom row are left out: there the
   obstacle meets the floor below the field of view.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass
class ColourRule:
    """Which pixels are obstacle-coloured (HSV, OpenCV ranges).

    Attributes:
        hues: ranges [low, high] of hue, 0–180 (OpenCV halves degrees); a pixel in any counts.
        min_saturation: least saturation, 0–255.
        min_value: least value (brightness), 0–255.
        min_area: least pixels of a blob; smaller ones are noise.
    """

    hues: list[list[int]] = field(default_factory=lambda: [[0, 10], [170, 180]], metadata={"min": 0, "max": 180})
    min_saturation: int = field(default=120, metadata={"min": 0, "max": 255})
    min_value: int = field(default=15, metadata={"min": 0, "max": 255})
    min_area: int = field(default=20, metadata={"min": 1, "max": 1_000_000})

    def __post_init__(self) -> None:
        for i, pair in enumerate(self.hues):
            if len(pair) != 2 or pair[0] > pair[1]:
                raise ValueError(f"hues[{i}]: expected [low, high] with low <= high, got {pair}")


@dataclass(frozen=True)
class Blob:
    """One obstacle-coloured region of an image.

    Attributes:
        bbox: (u0, v0, u1, v1) pixel bounds, u1 and v1 exclusive.
        area: pixels in the region.
        contour: outline pixel coordinates (M, 2), OpenCV order.
        foot: bottom-edge points (K, 2) ``(u, v)`` [px], one per column that does not reach the image bottom.
    """

    bbox: tuple[int, int, int, int]
    area: int
    contour: np.ndarray
    foot: np.ndarray


def obstacle_mask(image: np.ndarray, rule: ColourRule) -> np.ndarray:
    """Boolean (H, W) mask of the obstacle-coloured pixels of an RGB uint8 image."""
    hsv = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2HSV)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    in_hue = np.zeros(hue.shape, dtype=bool)
    for low, high in rule.hues:
        in_hue |= (hue >= low) & (hue <= high)
    return in_hue & (sat >= rule.min_saturation) & (val >= rule.min_value)


def detect(image: np.ndarray, rule: ColourRule) -> list[Blob]:
    """The obstacle blobs of an RGB image, largest first (see the module docstring)."""
    return blobs_of(obstacle_mask(image, rule), rule)


def blobs_of(obstacles: np.ndarray, rule: ColourRule) -> list[Blob]:
    """The blobs of an obstacle mask (:func:`obstacle_mask`), largest first."""
    mask = cv2.morphologyEx(obstacles.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    height = mask.shape[0]
    blobs = []
    for contour in contours:
        region = np.zeros_like(mask)
        cv2.drawContours(region, [contour], -1, 1, thickness=cv2.FILLED)
        region &= mask
        area = int(region.sum())
        if area < rule.min_area:
            continue
        u0, v0, w, h = cv2.boundingRect(contour)
        columns = region[v0:v0 + h, u0:u0 + w]
        present = columns.any(axis=0)
        lowest = h - 1 - np.argmax(columns[::-1], axis=0)  # last blob row of each column
        us = np.flatnonzero(present)
        vs = v0 + lowest[us]
        keep = vs < height - 1
        foot = np.column_stack([u0 + us[keep] + 0.5, vs[keep] + 1.0])
        blobs.append(Blob((u0, v0, u0 + w, v0 + h), area, contour.reshape(-1, 2), foot))
    return sorted(blobs, key=lambda b: -b.area)
