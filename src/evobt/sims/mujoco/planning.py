"""Grid path planning over the known map, for the navigation controller.

Walls and obstacles are inflated enough for a carried cube to swing clear; tables only
for the base, since the arm travels above table height.
"""

from __future__ import annotations

import heapq
import math
from functools import cache

import numpy as np

from evobt.sims.mujoco.scene import LAYOUT, ROOM_X, ROOM_Y, TABLES

CELL_M = 0.15
TALL_INFLATION_M = 0.6
TABLE_INFLATION_M = 0.36


@cache
def _occupancy() -> np.ndarray:
    """True where the base centre may not go; indexed [ix, iy]."""
    xs = ROOM_X[0] + CELL_M * (np.arange(int((ROOM_X[1] - ROOM_X[0]) / CELL_M)) + 0.5)
    ys = ROOM_Y[0] + CELL_M * (np.arange(int((ROOM_Y[1] - ROOM_Y[0]) / CELL_M)) + 0.5)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    blocked = (
        (gx < ROOM_X[0] + TALL_INFLATION_M)
        | (gx > ROOM_X[1] - TALL_INFLATION_M)
        | (gy < ROOM_Y[0] + TALL_INFLATION_M)
        | (gy > ROOM_Y[1] - TALL_INFLATION_M)
    )
    tall = [box for box in LAYOUT if box not in TABLES]
    for boxes, margin in ((tall, TALL_INFLATION_M), (TABLES, TABLE_INFLATION_M)):
        for box in boxes:
            dx = np.maximum(np.abs(gx - box.x) - box.half_x, 0.0)
            dy = np.maximum(np.abs(gy - box.y) - box.half_y, 0.0)
            blocked |= np.hypot(dx, dy) < margin
    return blocked


def _cell(x: float, y: float) -> tuple[int, int]:
    grid = _occupancy()
    ix = min(max(int((x - ROOM_X[0]) / CELL_M), 0), grid.shape[0] - 1)
    iy = min(max(int((y - ROOM_Y[0]) / CELL_M), 0), grid.shape[1] - 1)
    return ix, iy


def _centre(cell: tuple[int, int]) -> tuple[float, float]:
    return ROOM_X[0] + CELL_M * (cell[0] + 0.5), ROOM_Y[0] + CELL_M * (cell[1] + 0.5)


def _nearest_free(cell: tuple[int, int]) -> tuple[int, int] | None:
    grid = _occupancy()
    free = np.argwhere(~grid)
    if len(free) == 0:
        return None
    best = free[np.argmin(((free - np.array(cell)) ** 2).sum(axis=1))]
    return int(best[0]), int(best[1])


def _line_free(a: tuple[int, int], b: tuple[int, int]) -> bool:
    grid = _occupancy()
    steps = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1) * 2
    for k in range(steps + 1):
        t = k / steps
        if grid[round(a[0] + (b[0] - a[0]) * t), round(a[1] + (b[1] - a[1]) * t)]:
            return False
    return True


def plan(start: tuple[float, float], goal: tuple[float, float]) -> list[tuple[float, float]] | None:
    """Waypoints from ``start`` to ``goal`` (the last one is ``goal`` itself), or None."""
    grid = _occupancy()
    first = _nearest_free(_cell(*start)) if grid[_cell(*start)] else _cell(*start)
    last = _nearest_free(_cell(*goal)) if grid[_cell(*goal)] else _cell(*goal)
    if first is None or last is None:
        return None
    came: dict[tuple[int, int], tuple[int, int]] = {}
    cost = {first: 0.0}
    frontier = [(0.0, first)]
    moves = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy]
    while frontier:
        _, cell = heapq.heappop(frontier)
        if cell == last:
            break
        for dx, dy in moves:
            nxt = (cell[0] + dx, cell[1] + dy)
            if not (0 <= nxt[0] < grid.shape[0] and 0 <= nxt[1] < grid.shape[1]) or grid[nxt]:
                continue
            new_cost = cost[cell] + math.hypot(dx, dy)
            if new_cost < cost.get(nxt, math.inf):
                cost[nxt] = new_cost
                came[nxt] = cell
                heapq.heappush(frontier, (new_cost + math.hypot(last[0] - nxt[0], last[1] - nxt[1]), nxt))
    if last not in cost:
        return None
    path = [last]
    while path[-1] != first:
        path.append(came[path[-1]])
    path.reverse()
    corners = [path[0]]
    for index in range(1, len(path)):
        if not _line_free(corners[-1], path[index]):
            corners.append(path[index - 1])
    corners.append(path[-1])
    points = [_centre(c) for c in corners[1:]]
    if not points or math.dist(points[-1], goal) > 1e-9:
        points.append(goal)
    return points
