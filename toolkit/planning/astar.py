"""A* over an occupancy grid (8-connected, octile heuristic), with path smoothing by line of sight."""

from __future__ import annotations

import heapq
import math

import numpy as np

SQRT2 = math.sqrt(2.0)
_MOVES = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0), (-1, -1, SQRT2), (-1, 1, SQRT2), (1, -1, SQRT2), (1, 1, SQRT2)]


def nearest_free(blocked: np.ndarray, cell: tuple[int, int], max_radius: int = 30) -> tuple[int, int] | None:
    """The unblocked cell nearest to ``cell`` (itself when free), searching square rings outwards."""
    h, w = blocked.shape
    r0, c0 = cell
    if 0 <= r0 < h and 0 <= c0 < w and not blocked[r0, c0]:
        return cell
    for rad in range(1, max_radius + 1):
        best = None
        for r in range(r0 - rad, r0 + rad + 1):
            for c in (c0 - rad, c0 + rad) if abs(r - r0) != rad else range(c0 - rad, c0 + rad + 1):
                if 0 <= r < h and 0 <= c < w and not blocked[r, c]:
                    d = (r - r0) ** 2 + (c - c0) ** 2
                    if best is None or d < best[0]:
                        best = (d, (r, c))
        if best:
            return best[1]
    return None


def astar(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """Shortest 8-connected path of cells from ``start`` to ``goal`` avoiding ``blocked``; None if none.

    A blocked start is allowed (the robot may stand in an inflated margin) and the search leaves it.
    Diagonal moves may not cut blocked corners.
    """
    h, w = blocked.shape
    if not (0 <= goal[0] < h and 0 <= goal[1] < w) or blocked[goal]:
        return None
    if start == goal:
        return [start]
    gr, gc = goal

    def heur(r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        return (dr + dc) + (SQRT2 - 2) * min(dr, dc)

    g = np.full((h, w), np.inf)
    parent = np.full((h, w), -1, dtype=np.int64)
    closed = np.zeros((h, w), dtype=bool)
    g[start] = 0.0
    heap = [(heur(*start), 0.0, start[0], start[1])]
    while heap:
        _, gs, r, c = heapq.heappop(heap)
        if closed[r, c]:
            continue
        closed[r, c] = True
        if (r, c) == goal:
            break
        for dr, dc, cost in _MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or closed[nr, nc] or blocked[nr, nc]:
                continue
            if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                continue
            ng = gs + cost
            if ng < g[nr, nc]:
                g[nr, nc] = ng
                parent[nr, nc] = r * w + c
                heapq.heappush(heap, (ng + heur(nr, nc), ng, nr, nc))
    if not closed[goal]:
        return None
    path = [goal]
    cur = goal[0] * w + goal[1]
    start_flat = start[0] * w + start[1]
    while cur != start_flat:
        cur = int(parent.flat[cur])
        path.append((cur // w, cur % w))
    path.reverse()
    return path


def line_free(blocked: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True when the straight segment between two cells crosses no blocked cell."""
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) * 2 + 1
    rs = np.rint(np.linspace(a[0], b[0], n)).astype(int)
    cs = np.rint(np.linspace(a[1], b[1], n)).astype(int)
    return not bool(blocked[rs, cs].any())


def smooth(blocked: np.ndarray, path: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Drop waypoints that have line of sight past them (string pulling), keeping both ends."""
    if len(path) <= 2:
        return list(path)
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not line_free(blocked, path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return out


def path_distances(blocked: np.ndarray, start: tuple[int, int], max_steps: int | None = None) -> np.ndarray:
    """Approximate path length (in cells) from ``start`` to every cell, -1 where unreachable.

    A wavefront by repeated 8-connected dilation through free cells: each ring costs one step, so the
    length is the chessboard path length (within sqrt(2) of the true one); vectorized, a few ms on a
    100 x 100 grid. The start cell counts as free.
    """
    h, w = blocked.shape
    free = ~blocked
    free[start] = True
    dist = np.full((h, w), -1, dtype=np.int32)
    front = np.zeros((h, w), dtype=bool)
    front[start] = True
    seen = front.copy()
    dist[start] = 0
    limit = max_steps if max_steps is not None else h * w
    step = 0
    while front.any() and step < limit:
        step += 1
        grown = front.copy()
        grown[1:, :] |= front[:-1, :]
        grown[:-1, :] |= front[1:, :]
        grown[:, 1:] |= grown[:, :-1].copy()
        grown[:, :-1] |= grown[:, 1:].copy()
        grown &= free & ~seen
        dist[grown] = step
        seen |= grown
        front = grown
    return dist
