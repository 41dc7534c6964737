"""Geometry of the contact test on the patch: the tool ray against triangles, and face normals.

A contact event ([0079], [0086]) means the tool point is inside the surface and the tool axis, a ray
from the tool point towards the handle, passes through the contact face. So the test is a ray from the
tool point along +axis; the hit parameter t >= 0 is how deep the point sits below the face along the axis.
Barycentric coordinates are accepted with a small tolerance so a ray through an edge or a vertex is found
on at least one of the faces sharing it (face tracking then prefers the current face, so it is not
ambiguous which one).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.floating]


@dataclass(frozen=True)
class RayHit:
    face: int
    t: float                      # distance along the axis from the tool point to the face (>= 0: below it)
    bary: tuple[float, float, float]
    point: npt.NDArray[np.float64]  # the tool-mesh intersection point (506)


def ray_triangles(origin: FloatArray, direction: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray,
                  eps: float = 1e-9) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Moller-Trumbore against k triangles at once. a, b, c: (k, 3). Returns (hit mask, t, u, v)
    where the intersection is (1-u-v) a + u b + v c."""
    e1 = b - a
    e2 = c - a
    p = _cross(np.broadcast_to(direction, e2.shape), e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-30
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = _cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= -eps) & (v >= -eps) & (u + v <= 1.0 + eps)
    return hit, t, u, v


def closest_point_weights(p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> tuple[float, float, float]:
    """Barycentric weights of the point of triangle (a, b, c) nearest to p (Ericson's region test, as the
    firmware core's closest_point.hpp): >= 0, summing to 1, finite for a degenerate triangle too."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = float(ab @ ap), float(ac @ ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0
    bp = p - b
    d3, d4 = float(ab @ bp), float(ac @ bp)
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0 and d1 - d3 > 0.0:
        v = d1 / (d1 - d3)
        return 1.0 - v, v, 0.0
    cp = p - c
    d5, d6 = float(ab @ cp), float(ac @ cp)
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0 and d2 - d6 > 0.0:
        v = d2 / (d2 - d6)
        return 1.0 - v, 0.0, v
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0 and (d4 - d3) + (d5 - d6) > 0.0:
        v = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - v, v
    s = va + vb + vc
    if not s > 0.0:
        return 1.0, 0.0, 0.0
    v, u = vb / s, vc / s
    return 1.0 - v - u, v, u


def face_normals(x: FloatArray, faces: npt.NDArray[np.int64]) -> FloatArray:
    """Unit normals of the faces by their winding (counter-clockwise seen from outside)."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    n = _cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    return n / np.where(ln > 0.0, ln, 1.0)[:, None]


def first_hit(origin: FloatArray, direction: FloatArray, x: FloatArray, faces: npt.NDArray[np.int64],
              candidates: npt.NDArray[np.int64], t_min: float, prefer: int = -1) -> RayHit | None:
    """The candidate face the tool ray passes through with t >= t_min, preferring `prefer` when it is
    hit (block 540 keeps the current face while the ray still passes through it), else the smallest t."""
    if candidates.size == 0:
        return None
    tri = faces[candidates]
    hit, t, u, v = ray_triangles(origin, direction, x[tri[:, 0]], x[tri[:, 1]], x[tri[:, 2]])
    hit &= t >= t_min
    if not np.any(hit):
        return None
    k = -1
    if prefer >= 0:
        where = np.nonzero((candidates == prefer) & hit)[0]
        if where.size:
            k = int(where[0])
    if k < 0:
        idx = np.nonzero(hit)[0]
        k = int(idx[np.argmin(t[idx])])
    bary = (1.0 - float(u[k]) - float(v[k]), float(u[k]), float(v[k]))
    f = int(candidates[k])
    point = np.asarray(origin, dtype=np.float64) + float(t[k]) * np.asarray(direction, dtype=np.float64)
    return RayHit(f, float(t[k]), bary, point)


class FixedFaces:
    """The tool-ray test against faces whose vertices do not move (the home positions, [0108]).

    Everything that depends only on the triangles is computed once at patch load: the normal N, N . a0,
    and the dual basis G1, G2 of the edges (G_i . e_j = delta_ij within the plane), so a tick's test of
    every face is two matrix-vector products (N, G1, G2 stacked, against p and d): t = (N.a0 - N.p) / (N.d),
    and the barycentric
    u = G1.(p - a0) + t G1.d, v likewise. A patch has at most a few dozen faces, so testing them all costs
    less than selecting the candidates first; block 540's preference for the current face and then its
    neighbours is applied to the result."""

    def __init__(self, x: FloatArray, faces: npt.NDArray[np.int64]) -> None:
        a0, a1, a2 = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
        e1, e2 = a1 - a0, a2 - a0
        n = _cross(e1, e2)
        nn = np.einsum("ij,ij->i", n, n)
        # Dual basis: g1 = (e2 x n) / |n|^2, g2 = (n x e1) / |n|^2 satisfy g1.e1 = 1, g1.e2 = 0, ...
        self.g1 = _cross(e2, n) / nn[:, None]
        self.g2 = _cross(n, e1) / nn[:, None]
        self.n = n / np.sqrt(nn)[:, None]
        self.na0 = np.einsum("ij,ij->i", self.n, a0)
        self.g1a0 = np.einsum("ij,ij->i", self.g1, a0)
        self.g2a0 = np.einsum("ij,ij->i", self.g2, a0)
        self.a0 = a0
        # n, g1, g2 stacked: a tick's test is two matrix-vector products (point and direction) instead of six.
        self.stack = np.concatenate([self.n, self.g1, self.g2])
        self.f = len(faces)

    def test(self, p: FloatArray, d: FloatArray, eps: float = 1e-9) -> tuple[FloatArray, FloatArray,
                                                                            FloatArray, FloatArray]:
        """(hit mask, t, u, v) for every face; hit needs t >= 0 (the tool point below the face)."""
        f = self.f
        sp, sd = self.stack @ p, self.stack @ d
        nd = sd[:f]
        ok = np.abs(nd) > 1e-12
        t = (self.na0 - sp[:f]) / np.where(ok, nd, 1.0)
        u = sp[f:2 * f] - self.g1a0 + t * sd[f:2 * f]
        v = sp[2 * f:] - self.g2a0 + t * sd[2 * f:]
        hit = ok & (t >= 0.0) & (u >= -eps) & (v >= -eps) & (u + v <= 1.0 + eps)
        return hit, t, u, v


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product; np.cross's generality costs more than the arithmetic here."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out
