"""Tripod statics: support-triangle margins, the CoM shift target, and the stance-force QP."""

from __future__ import annotations

import logging

import numpy as np
import numpy.typing as npt
import quadprog

from hal.types import FloatArray

log = logging.getLogger(__name__)


def _convex_hull_ccw(pts: FloatArray) -> FloatArray:
    """Counter-clockwise hull of a few 2D points (monotone chain)."""
    p = sorted(map(tuple, np.asarray(pts, dtype=np.float64)))
    if len(p) <= 2:
        return np.array(p)

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    upper: list[tuple[float, ...]] = []
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


def _edges(feet_xy: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(vertices, inward unit normals) of the support polygon's edges (CCW hull)."""
    hull = _convex_hull_ccw(feet_xy) if len(feet_xy) > 3 else _ccw3(feet_xy)
    e = np.roll(hull, -1, axis=0) - hull
    n = np.column_stack([-e[:, 1], e[:, 0]])
    return hull, n / np.linalg.norm(n, axis=1, keepdims=True)


def _ccw3(pts: FloatArray) -> FloatArray:
    a, b, c = pts
    cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return pts if cross > 0 else pts[::-1]


def support_margin(point_xy: npt.ArrayLike, feet_xy: npt.ArrayLike) -> float:
    """Signed distance (m) from ``point_xy`` to the support polygon's edges (> 0 inside)."""
    hull, n = _edges(np.asarray(feet_xy, dtype=np.float64)[:, :2])
    p = np.asarray(point_xy, dtype=np.float64)[:2]
    return float(np.min(np.einsum("ij,ij->i", n, p - hull)))


def com_target(com_xy: npt.ArrayLike, feet_xy: npt.ArrayLike, margin_m: float) -> FloatArray:
    """The point nearest ``com_xy`` whose support margin is at least ``margin_m``.

    Moves along inward edge normals (a few passes); falls back toward the incentre when the
    margin cannot be met (a narrow triangle)."""
    hull = _convex_hull_ccw(np.asarray(feet_xy, dtype=np.float64)[:, :2])
    p = np.asarray(com_xy, dtype=np.float64)[:2].copy()
    for _ in range(6):
        worst, n_worst = np.inf, np.zeros(2)
        for i in range(len(hull)):
            a, b = hull[i], hull[(i + 1) % len(hull)]
            e = b - a
            n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
            d = float(n @ (p - a))
            if d < worst:
                worst, n_worst = d, n
        if worst >= margin_m - 1e-6:
            return p
        p = p + (margin_m - worst) * n_worst
    centre = hull.mean(axis=0)
    if support_margin(p, hull) < margin_m:
        log.warning("support polygon too narrow for a %.3f m margin; using its centre", margin_m)
        return centre
    return p


def skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def stance_force_qp(
    feet: FloatArray,
    com: FloatArray,
    wrench: FloatArray,
    load: FloatArray,
    mu: float,
    min_normal_n: float,
    max_normal_n: float,
    torque_weight: float = 10.0,
    eps: float = 1e-3,
) -> FloatArray:
    """World-frame foot forces (4, 3) that best produce ``wrench`` = [force, torque about com].

    Feet with ``load`` 0 carry nothing; a foot with load 0 < α < 1 has its normal force bounded
    by α·max_normal_n (the smooth load ramp); loaded feet keep at least α·min_normal_n.
    Friction pyramids with coefficient ``mu`` (flat treads, normal +z).
    """
    legs = [i for i in range(4) if load[i] > 1e-3]
    out = np.zeros((4, 3))
    if not legs:
        return out
    n = 3 * len(legs)
    a = np.zeros((6, n))
    for k, i in enumerate(legs):
        a[0:3, 3 * k : 3 * k + 3] = np.eye(3)
        a[3:6, 3 * k : 3 * k + 3] = skew(feet[i] - com)
    w = np.diag([1.0, 1.0, 1.0, torque_weight, torque_weight, torque_weight])
    hess = a.T @ w @ a + eps * np.eye(n)
    lin = a.T @ w @ wrench
    k = len(legs)
    cons = np.zeros((6 * k, n))
    lows = np.zeros(6 * k)
    for j, i in enumerate(legs):
        r, fz = 6 * j, 3 * j + 2
        cons[r, fz] = 1.0  # fz ≥ low
        lows[r] = min_normal_n * load[i] if load[i] >= 0.999 else 0.0
        cons[r + 1, fz] = -1.0  # fz ≤ α·max
        lows[r + 1] = -max_normal_n * load[i]
        cons[r + 2 : r + 6, fz] = mu  # μ fz ∓ ft ≥ 0
        cons[r + 2, 3 * j], cons[r + 3, 3 * j] = -1.0, 1.0
        cons[r + 4, 3 * j + 1], cons[r + 5, 3 * j + 1] = -1.0, 1.0
    try:
        sol = quadprog.solve_qp(hess, lin, cons.T, lows)[0]
    except ValueError as e:
        log.debug("stance-force QP failed (%s); least-squares split", e)
        sol = np.linalg.lstsq(a, wrench, rcond=None)[0]
    for k, i in enumerate(legs):
        out[i] = sol[3 * k : 3 * k + 3]
    return out
