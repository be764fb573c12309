"""The corridor optimum: the shortest path from S to T that crosses given link lines in order.

Consecutive link lines bound a common convex cell, so they form a channel and the funnel
algorithm (string pulling) solves it exactly in linear time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.freespace.frame import Frame
from planner.geometry import frozen, path_length
from planner.search.optimum import Optimum


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """> 0 when b lies to the left of the ray o -> a."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def orient_portals(start: Sequence[float] | np.ndarray, target: Sequence[float] | np.ndarray,
                   portals: np.ndarray) -> np.ndarray:
    """(n, 2) booleans per portal: True where end B is on the traveller's left."""
    s = np.asarray(start, dtype=float)
    t = np.asarray(target, dtype=float)
    mids = portals.mean(axis=1)
    n = len(portals)
    flip = np.zeros(n, dtype=bool)
    for i, (a, b) in enumerate(portals):
        prev = s if i == 0 else mids[i - 1]
        nxt = t if i == n - 1 else mids[i + 1]
        side = _cross(a, b, prev)
        if abs(side) <= 1e-13 * (np.abs(a).max() + np.abs(b - a).max()) * np.abs(b - a).max():
            side = -_cross(a, b, nxt)
        if side == 0.0:
            side = -_cross(a, b, a + (t - s))
        flip[i] = side > 0  # prev on the left of A->B: travelling across, B is on the left
    return flip


def corridor_optimum(start: Sequence[float], target: Sequence[float],
                     portals: np.ndarray, frame: Frame | None = None) -> Optimum:
    """Shortest S -> T path crossing ``portals`` (n, 2, 2) in order: the funnel algorithm.

    Returns the path as S, Q_1 .. Q_n, T (one point per portal) so it is directly comparable
    with a colony's path, with the lambda of each crossing. The funnel runs in ``frame`` (the
    scene's normalised frame; by default one around the points), so its cross products
    neither under- nor overflow at any scale.
    """
    s0 = np.asarray(start, dtype=float)
    t0 = np.asarray(target, dtype=float)
    world = np.asarray(portals, dtype=float).reshape(-1, 2, 2)
    n = len(world)
    if n == 0:
        path = np.array([s0, t0])
        return Optimum(path_length(path), frozen(path, float), frozen(np.zeros(0), float))
    if frame is None:
        frame = Frame.around(np.vstack([world.reshape(-1, 2), s0, t0]))
    s, t, portals = frame.local(s0), frame.local(t0), frame.local(world)
    flip = orient_portals(s, t, portals)
    lefts = [s] + [p[1] if f else p[0] for p, f in zip(portals, flip)] + [t]
    rights = [s] + [p[0] if f else p[1] for p, f in zip(portals, flip)] + [t]
    # Cross products are length^2; their rounding error grows with |coordinates| * extent.
    every = np.vstack([portals.reshape(-1, 2), s, t])
    extent = float(np.ptp(every, axis=0).max())
    eps = 1e-13 * (float(np.abs(every).max()) + extent) * extent

    # The funnel loop runs on Python floats: it takes O(n) steps per apex restart, and numpy
    # scalars cost ~20x more per operation (a 3000-gon's 1500 portals: 9.8 s -> 0.6 s).
    ls = [tuple(p) for p in np.asarray(lefts).tolist()]
    rs = [tuple(p) for p in np.asarray(rights).tolist()]
    corner_idx = _funnel(ls, rs, eps, n)
    corners = [(0, s)] + [(k, np.array(p)) for k, p in corner_idx]
    corners.append((n + 1, t))

    lambdas = np.empty(n)
    for (j, pj), (k, pk) in zip(corners[:-1], corners[1:]):
        for m in range(j + 1, k + 1):
            if m > n:
                continue
            lambdas[m - 1] = _crossing(pj, pk, portals[m - 1])
        if 1 <= j <= n:
            a, b = portals[j - 1]
            lambdas[j - 1] = _param_on(a, b, pj)
    lambdas += 0.0  # no -0.0 in the output
    pts = portals[:, 0] + (portals[:, 1] - portals[:, 0]) * lambdas[:, None]
    length = path_length(np.vstack([s, pts, t])) * frame.scale
    wpts = world[:, 0] + (world[:, 1] - world[:, 0]) * lambdas[:, None]
    path = np.vstack([s0, wpts, t0])
    return Optimum(length, frozen(path, float), frozen(lambdas, float))


def _funnel(lefts: list[tuple[float, float]], rights: list[tuple[float, float]], eps: float,
            n: int) -> list[tuple[int, tuple[float, float]]]:
    """The funnel (string pulling) over the channel's left and right points (index 0 is S,
    the last T): the apexes after S, as (channel index, point).

    Cross products are written out inline (this loop is the whole cost of a long corridor):
    ``c(o, a, b) = (a - o) x (b - o)``, with o the apex.
    """
    s = lefts[0]
    apex, left, right = s, s, s
    ox, oy = s
    apex_i = left_i = right_i = 0
    out: list[tuple[int, tuple[float, float]]] = []
    i = 1
    count = len(lefts)
    budget = 4 * (n + 2) ** 2  # each restart moves the apex forward; this is a safety net
    while i < count:
        budget -= 1
        if budget < 0:  # pragma: no cover - would be a bug, never hang a server on it
            raise RuntimeError("funnel algorithm did not converge")
        lp, rp = lefts[i], rights[i]
        # Tighten the right side of the funnel (a repeated endpoint only moves its index).
        if rp == right:
            right_i = i
        else:
            rx, ry = rp[0] - ox, rp[1] - oy
            if (right[0] - ox) * ry - (right[1] - oy) * rx >= -eps:
                lx, ly = left[0] - ox, left[1] - oy
                side = lx * ry - ly * rx
                if apex == right or side < -eps or (
                        side <= eps and rx * rx + ry * ry <= lx * lx + ly * ly):
                    right, right_i = rp, i
                else:
                    apex, apex_i = left, left_i
                    ox, oy = apex
                    out.append((apex_i, apex))
                    left = right = apex
                    left_i = right_i = apex_i
                    i = apex_i + 1
                    continue
        # Tighten the left side.
        if lp == left:
            left_i = i
        else:
            px, py = lp[0] - ox, lp[1] - oy
            if (left[0] - ox) * py - (left[1] - oy) * px <= eps:
                qx, qy = right[0] - ox, right[1] - oy
                side = qx * py - qy * px
                if apex == left or side > eps or (
                        side >= -eps and px * px + py * py <= qx * qx + qy * qy):
                    left, left_i = lp, i
                else:
                    apex, apex_i = right, right_i
                    ox, oy = apex
                    out.append((apex_i, apex))
                    left = right = apex
                    left_i = right_i = apex_i
                    i = apex_i + 1
                    continue
        i += 1
    return out


def _param_on(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> float:
    d = b - a
    return float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0))


def _crossing(p: np.ndarray, q: np.ndarray, portal: np.ndarray) -> float:
    """Lambda where the segment p-q meets the portal's line (clipped to the portal)."""
    a, b = portal
    u = b - a
    r = q - p
    den = r[0] * u[1] - r[1] * u[0]
    if abs(den) <= 1e-300:
        return _param_on(a, b, p)
    lam = ((a[0] - p[0]) * r[1] - (a[1] - p[1]) * r[0]) / den
    return float(np.clip(lam, 0.0, 1.0))
