"""`rgb_array` frames of the formation world, drawn with numpy only (top view).

Arena floor, the track line, robots (leader red, followers blue shades) with a heading tick,
and every active IR cone (a sensor with a finite reading) as a translucent red sector, like
the poster's V-REP screenshots (Fig. 3).
"""

from __future__ import annotations

import numpy as np

from formation.physics import epuck

FLOOR = np.array([236, 236, 228], np.uint8)
LINE = np.array([40, 40, 40], np.uint8)
WALL = np.array([90, 90, 90], np.uint8)
LEADER = np.array([200, 40, 40], np.uint8)
CONE = np.array([255, 60, 60], np.float64)


def _follower_colour(i: int, n: int) -> np.ndarray:
    t = i / max(n, 1)
    return np.array([30 + 60 * t, 90 + 100 * t, 200 - 40 * t], np.uint8)


def draw_frame(
    poses: np.ndarray,
    track_xy: np.ndarray,
    arena_side: float,
    readings: np.ndarray,
    *,
    aperture_rad: float,
    range_m: float,
    size: int = 400,
    bearings: np.ndarray = epuck.IR_BEARINGS_RAD,
    body_radius: float = epuck.BODY_RADIUS_M,
) -> np.ndarray:
    """(size, size, 3) uint8 image of the world; y points up."""
    half = arena_side / 2
    scale = size / arena_side
    image = np.empty((size, size, 3), np.uint8)
    image[:] = FLOOR
    border = max(2, size // 100)
    image[:border], image[-border:], image[:, :border], image[:, -border:] = WALL, WALL, WALL, WALL
    coords = (np.arange(size) + 0.5) / scale - half
    gx, gy = np.meshgrid(coords, coords[::-1])  # row 0 is the top (+y)

    def to_pixel(xy: np.ndarray) -> np.ndarray:
        cols = ((xy[:, 0] + half) * scale).astype(int)
        rows = ((half - xy[:, 1]) * scale).astype(int)
        return np.clip(np.column_stack([rows, cols]), 0, size - 1)

    dense = np.concatenate([track_xy, np.roll(track_xy, -1, axis=0)], axis=1)
    samples = np.linspace(0, 1, 8)[:, None, None]
    points = (dense[None, :, :2] * (1 - samples) + dense[None, :, 2:] * samples).reshape(-1, 2)
    line = to_pixel(points)
    for dr in (-1, 0, 1):
        image[np.clip(line[:, 0] + dr, 0, size - 1), line[:, 1]] = LINE

    overlay = np.zeros((size, size), bool)
    for (x, y, heading), row in zip(poses, readings):
        for bearing, reading in zip(bearings, row):
            if not np.isfinite(reading):
                continue
            direction = heading + bearing
            sx, sy = x + body_radius * np.cos(direction), y + body_radius * np.sin(direction)
            dx, dy = gx - sx, gy - sy
            angle = np.angle(np.exp(1j * (np.arctan2(dy, dx) - direction)))
            overlay |= (dx * dx + dy * dy <= range_m * range_m) & (np.abs(angle) <= aperture_rad / 2)
    image[overlay] = (0.55 * image[overlay] + 0.45 * CONE).astype(np.uint8)

    n = len(poses)
    for i, (x, y, heading) in enumerate(poses):
        colour = LEADER if i == 0 else _follower_colour(i, n)
        disc = (gx - x) ** 2 + (gy - y) ** 2 <= body_radius**2
        image[disc] = colour
        tick = np.linspace(0, body_radius, 12)
        tip = to_pixel(np.column_stack([x + tick * np.cos(heading), y + tick * np.sin(heading)]))
        image[tip[:, 0], tip[:, 1]] = 255
    return image
