"""Raster drawing with numpy only (no matplotlib in the env): camera crops and the full view.

Images are uint8 (H, W, 3), row 0 at the top; world y points up. A :class:`View` maps world
coordinates to pixels: pixel (row, col) covers x in [x_min + col sx, x_min + (col+1) sx) and
y in [y_max - (row+1) sy, y_max - row sy).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

WHITE = (255, 255, 255)
WIRE = (40, 40, 40)
WIRE_FILL = (190, 190, 190)
WALL = (130, 130, 130)
LOOP = (30, 90, 220)
CROSSING = (20, 170, 60)
ROI = (220, 40, 200)
FEATURE_OFF = (225, 225, 225)


class View(NamedTuple):
    """World rectangle shown by an image."""

    x_min: float
    """World x of the image's left edge."""
    y_max: float
    """World y of the image's top edge."""
    pixel_w: float
    """World width of one pixel (sx)."""
    pixel_h: float
    """World height of one pixel (sy)."""
    height: int
    """Image height, pixels."""
    width: int
    """Image width, pixels."""


def centred_view(x: float, y: float, height: int, width: int, pixel_h: float, pixel_w: float) -> View:
    """Axis-aligned view of ``height`` x ``width`` pixels centred on (x, y)."""
    return View(x - width * pixel_w / 2.0, y + height * pixel_h / 2.0, pixel_w, pixel_h, height, width)


def fitted_view(points: np.ndarray, margin: float, max_pixels: int) -> View:
    """Square-pixel view containing ``points`` plus ``margin``, longest side ``max_pixels``."""
    low = points.min(axis=0) - margin
    high = points.max(axis=0) + margin
    pixel = float(max(high - low)) / max_pixels
    width = max(1, int(math.ceil((high[0] - low[0]) / pixel)))
    height = max(1, int(math.ceil((high[1] - low[1]) / pixel)))
    return View(float(low[0]), float(high[1]), pixel, pixel, height, width)


def blank(view: View) -> np.ndarray:
    """White image of the view's size."""
    return np.full((view.height, view.width, 3), 255, dtype=np.uint8)


def to_pixels(view: View, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer (rows, cols) of world points (may fall outside the image)."""
    cols = np.floor((xs - view.x_min) / view.pixel_w).astype(np.int64)
    rows = np.floor((view.y_max - ys) / view.pixel_h).astype(np.int64)
    return rows, cols


def box_offsets(radius: float, pixel_h: float, pixel_w: float) -> tuple[np.ndarray, np.ndarray]:
    """Pixel offsets (drow, dcol) of every pixel that can hold a centre within ``radius`` of a point
    inside the pixel at offset (0, 0)."""
    reach_r = int(math.ceil(radius / pixel_h)) + 1
    reach_c = int(math.ceil(radius / pixel_w)) + 1
    dr, dc = np.mgrid[-reach_r : reach_r + 1, -reach_c : reach_c + 1]
    return dr.ravel(), dc.ravel()


def stamp(
    image: np.ndarray, view: View, xs: np.ndarray, ys: np.ndarray, radius: float, colour: tuple[int, int, int]
) -> None:
    """Paint every pixel whose centre is within world ``radius`` of one of the points (xs, ys),
    and the pixel containing each point (so thin lines never vanish)."""
    reach = radius + 2.0 * max(view.pixel_h, view.pixel_w)
    keep = (
        (xs >= view.x_min - reach)
        & (xs <= view.x_min + view.width * view.pixel_w + reach)
        & (ys <= view.y_max + reach)
        & (ys >= view.y_max - view.height * view.pixel_h - reach)
    )
    xs, ys = xs[keep], ys[keep]
    rows, cols = to_pixels(view, xs, ys)
    dr, dc = box_offsets(radius, view.pixel_h, view.pixel_w)
    rows = rows[:, None] + dr[None, :]
    cols = cols[:, None] + dc[None, :]
    centre_x = view.x_min + (cols + 0.5) * view.pixel_w
    centre_y = view.y_max - (rows + 0.5) * view.pixel_h
    near = (centre_x - xs[:, None]) ** 2 + (centre_y - ys[:, None]) ** 2 <= radius * radius
    near |= (dr == 0) & (dc == 0)
    rows, cols = rows[near], cols[near]
    inside = (rows >= 0) & (rows < view.height) & (cols >= 0) & (cols < view.width)
    image[rows[inside], cols[inside]] = colour


def polyline(
    image: np.ndarray, view: View, points: np.ndarray, colour: tuple[int, int, int], radius: float = 0.0
) -> None:
    """Draw the polyline through ``points`` (n, 2), sampled at half a pixel, ``radius`` thick."""
    step = 0.5 * min(view.pixel_h, view.pixel_w)
    pieces = []
    for start, end in zip(points[:-1], points[1:], strict=True):
        n = max(2, int(math.ceil(np.linalg.norm(end - start) / step)) + 1)
        pieces.append(start + np.linspace(0.0, 1.0, n)[:, None] * (end - start))
    dense = np.concatenate(pieces) if pieces else points
    stamp(image, view, dense[:, 0], dense[:, 1], radius, colour)


def wire_outline(wire: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The two edges of the wire band: the points offset by +-``radius`` along the local normal
    (left edge first); the normal at a point is that of the chord between its neighbours."""
    tangent = np.gradient(wire, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    return wire + radius * normal, wire - radius * normal


def loop_outline(corners: np.ndarray) -> np.ndarray:
    """Closed outline A-B-D-C-A of the loop from its corners A, B, C, D (rows of ``corners``)."""
    a, b, c, d = corners
    return np.array([a, b, d, c, a])


def feature_strip(bits: np.ndarray, blocks: tuple[int, ...], width: int, cell: int = 12) -> np.ndarray:
    """Image of the one-hot observation: one row of cells per feature block, set bits in colour."""
    image = np.full((cell * len(blocks) + 4, width, 3), 255, dtype=np.uint8)
    start = 0
    for row, size in enumerate(blocks):
        for k in range(size):
            top, left = 2 + row * cell, 2 + k * cell
            if left + cell - 2 > width:
                break
            colour = LOOP if bits[start + k] else FEATURE_OFF
            image[top : top + cell - 2, left : left + cell - 2] = colour
        start += size
    return image
