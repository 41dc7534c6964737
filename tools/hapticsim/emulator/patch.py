"""The local patch the host hands to the board ([0087]-[0104], DESIGN.md "Who does what").

The patch is the current contact face, its level-one-connected nodes, every spring among them, and the
springs from them to the level-two ring. Ring nodes are ordinary entries of the node arrays flagged
`ring`: the board holds them where the host last said (ring updates move them) and never integrates them.

Everything is a flat array (data-oriented: the loop walks arrays, no per-node objects). `validate()`
checks every field and raises PatchError naming the field, the element index, the value and what was
expected, so a malformed download becomes a clear fault reply instead of a crash.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt


class PatchError(ValueError):
    """A patch field is malformed. Carries the field name, element index, offending value, expectation."""

    def __init__(self, field_name: str, index: int, value: Any, expected: str) -> None:
        self.field = field_name
        self.index = index
        self.value = value
        self.expected = expected
        where = f"{field_name}[{index}]" if index >= 0 else field_name
        super().__init__(f"patch {where} = {value!r}: expected {expected}")


@dataclass
class Patch:
    patch_id: int
    positions: npt.NDArray[np.float64]      # (n, 3) current node positions (m)
    homes: npt.NDArray[np.float64]          # (n, 3) home positions (m)
    masses: npt.NDArray[np.float64]         # (n,) kg
    home_ks: npt.NDArray[np.float64]        # (n,) home spring constants (N/m)
    home_kd: npt.NDArray[np.float64]        # (n,) home spring damping (N s/m)
    springs: npt.NDArray[np.int64]          # (m, 2) node indices
    spring_ks: npt.NDArray[np.float64]      # (m,)
    spring_kd: npt.NDArray[np.float64]      # (m,)
    spring_rest: npt.NDArray[np.float64]    # (m,)
    faces: npt.NDArray[np.int64]            # (f, 3) node indices, counter-clockwise seen from outside
    contact_face: int                       # index into faces
    ring: npt.NDArray[np.bool_]             # (n,) True: level-two ring node, held fixed
    friction: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # (f,) or empty
    cut_threshold: float = 0.0              # N, 0 = this material is never cut ([0112])
    material_flags: int = 0
    cut_release: float = 1.0                # [0117] a cut stops below cut_release x cut_threshold (1: the patent)
    cut_keep: float = 1.0                   # [0112] share of the force rendered while cutting
    node_ids: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # (n,) host
    face_ids: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # (f,) host
    spring_power: float = 0.0               # [0130] the springs pull with k_s |e|^p: p (1 <= p <= 10); 0: Hooke
    return_scale: float = 0.0               # claims 10-12, 40-44: feedback from return half-springs this many
    #                                         times the forward ones (home spring included); 0: the net force
    # node_ids / face_ids: the host mesh's indices (empty: the patch's own indices); a node in two patches keeps
    # the board's state across the swap by its id (ring nodes have none: -1).

    @property
    def node_count(self) -> int:
        return int(self.positions.shape[0])

    def copy(self) -> "Patch":
        return Patch(self.patch_id, self.positions.copy(), self.homes.copy(), self.masses.copy(),
                     self.home_ks.copy(), self.home_kd.copy(), self.springs.copy(), self.spring_ks.copy(),
                     self.spring_kd.copy(), self.spring_rest.copy(), self.faces.copy(), self.contact_face,
                     self.ring.copy(), self.friction.copy(), self.cut_threshold, self.material_flags,
                     self.cut_release, self.cut_keep, self.node_ids.copy(), self.face_ids.copy(),
                     self.spring_power, self.return_scale)

    def node_id_array(self) -> npt.NDArray[np.int64]:
        """The host id of every node (the patch index where none was given; -1 for a ring node without one)."""
        return self.node_ids if self.node_ids.size else np.arange(self.node_count, dtype=np.int64)

    def validate(self, max_nodes: int = 64, max_springs: int = 256, max_faces: int = 128) -> None:
        n = self.node_count
        if n < 3 or n > max_nodes:
            raise PatchError("node_count", -1, n, f"3..{max_nodes} nodes")
        _check_vectors("positions", self.positions, n)
        _check_vectors("homes", self.homes, n)
        _check_per("masses", self.masses, n, lambda v: v > 0.0, "a finite mass > 0 kg")
        _check_per("home_ks", self.home_ks, n, lambda v: v >= 0.0, "a finite ks >= 0 N/m")
        _check_per("home_kd", self.home_kd, n, lambda v: v >= 0.0, "a finite kd >= 0 N s/m")
        if self.ring.shape != (n,):
            raise PatchError("ring", -1, self.ring.shape, f"one flag per node, shape ({n},)")
        m = int(self.springs.shape[0]) if self.springs.ndim == 2 else -1
        if self.springs.ndim != 2 or self.springs.shape[1] != 2 or m > max_springs:
            raise PatchError("springs", -1, self.springs.shape, f"shape (m, 2) with m <= {max_springs}")
        for i in range(m):
            a, b = int(self.springs[i, 0]), int(self.springs[i, 1])
            if not (0 <= a < n and 0 <= b < n) or a == b:
                raise PatchError("springs", i, (a, b), f"two distinct node indices in 0..{n - 1}")
        _check_per("spring_ks", self.spring_ks, m, lambda v: v >= 0.0, "a finite ks >= 0 N/m")
        _check_per("spring_kd", self.spring_kd, m, lambda v: v >= 0.0, "a finite kd >= 0 N s/m")
        _check_per("spring_rest", self.spring_rest, m, lambda v: v >= 0.0, "a finite rest length >= 0 m")
        nf = int(self.faces.shape[0]) if self.faces.ndim == 2 else -1
        if self.faces.ndim != 2 or self.faces.shape[1] != 3 or nf < 1 or nf > max_faces:
            raise PatchError("faces", -1, self.faces.shape, f"shape (f, 3) with 1 <= f <= {max_faces}")
        for i in range(nf):
            tri = [int(v) for v in self.faces[i]]
            if any(not 0 <= v < n for v in tri) or len(set(tri)) != 3:
                raise PatchError("faces", i, tuple(tri), f"three distinct node indices in 0..{n - 1}")
            a, b, c = (self.homes[v] for v in tri)
            if not float(np.linalg.norm(np.cross(b - a, c - a))) > 0.0:
                raise PatchError("faces", i, tuple(tri), "a face of non-zero area at the home positions")
        if not 0 <= self.contact_face < nf:
            raise PatchError("contact_face", -1, self.contact_face, f"a face index in 0..{nf - 1}")
        if np.all(self.ring[self.faces[self.contact_face]]):
            raise PatchError("contact_face", -1, self.contact_face, "a face with at least one non-ring node")
        if self.friction.size not in (0, nf):
            raise PatchError("friction", -1, self.friction.size, f"0 or {nf} coefficients")
        _check_per("friction", self.friction, int(self.friction.size), lambda v: v >= 0.0, "finite >= 0")
        if not (np.isfinite(self.cut_threshold) and self.cut_threshold >= 0.0):
            raise PatchError("cut_threshold", -1, self.cut_threshold, "a finite threshold >= 0 N")
        if not (np.isfinite(self.cut_release) and 0.0 < self.cut_release <= 1.0):
            raise PatchError("cut_release", -1, self.cut_release, "a fraction in (0, 1]")
        if not (np.isfinite(self.cut_keep) and 0.0 <= self.cut_keep <= 1.0):
            raise PatchError("cut_keep", -1, self.cut_keep, "a fraction in [0, 1]")
        if not (self.spring_power == 0.0 or (np.isfinite(self.spring_power) and 1.0 <= self.spring_power <= 10.0)):
            raise PatchError("spring_power", -1, self.spring_power, "0 (Hooke) or an exponent 1 <= p <= 10")
        if not (np.isfinite(self.return_scale) and self.return_scale >= 0.0):
            raise PatchError("return_scale", -1, self.return_scale, "a finite scale >= 0 (0: the net force)")
        for name, ids, count in (("node_ids", self.node_ids, n), ("face_ids", self.face_ids, nf)):
            if ids.size not in (0, count):
                raise PatchError(name, -1, ids.size, f"0 or {count} ids")
            given = ids[ids >= 0]
            if given.size != np.unique(given).size:
                dup = int(next(i for i, v in enumerate(ids) if v >= 0 and np.count_nonzero(ids == v) > 1))
                raise PatchError(name, dup, int(ids[dup]), "an id not repeated in the patch")


def _check_vectors(name: str, a: npt.NDArray[Any], n: int) -> None:
    if a.shape != (n, 3):
        raise PatchError(name, -1, a.shape, f"shape ({n}, 3)")
    bad = np.nonzero(~np.all(np.isfinite(a), axis=1))[0]
    if bad.size:
        i = int(bad[0])
        raise PatchError(name, i, tuple(float(v) for v in a[i]), "finite coordinates (m)")


def _check_per(name: str, a: npt.NDArray[Any], n: int, ok: Any, expected: str) -> None:
    if a.shape != (n,):
        raise PatchError(name, -1, a.shape, f"shape ({n},)")
    for i in range(n):
        v = float(a[i])
        if not (np.isfinite(v) and ok(v)):
            raise PatchError(name, i, v, expected)


def grid_patch(rows: int = 5, cols: int = 5, spacing: float = 0.01, ks: float = 200.0, kd: float = 0.5,
               home_ks: float = 50.0, home_kd: float = 0.2, mass: float = 0.002, rest_factor: float = 1.0,
               origin: tuple[float, float, float] = (0.0, 0.0, 0.0), patch_id: int = 1,
               cut_threshold: float = 0.0) -> Patch:
    """A flat rows x cols grid in the z = 0 plane, outward normal +z; the border nodes form the ring.

    The contact face is the first triangle of the centre cell. Used by tests, scenarios and benchmarks
    (and as the host stub's patch).
    """
    ox, oy, oz = origin
    ij = [(i, j) for i in range(rows) for j in range(cols)]
    pos = np.array([[ox + j * spacing, oy + i * spacing, oz] for i, j in ij], dtype=np.float64)
    idx = {p: k for k, p in enumerate(ij)}
    faces: list[tuple[int, int, int]] = []
    for i in range(rows - 1):
        for j in range(cols - 1):
            a, b, c, d = idx[(i, j)], idx[(i, j + 1)], idx[(i + 1, j)], idx[(i + 1, j + 1)]
            faces.append((a, b, d))
            faces.append((a, d, c))
    edges: set[tuple[int, int]] = set()
    for f in faces:
        for u, v in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            edges.add((min(u, v), max(u, v)))
    springs = np.array(sorted(edges), dtype=np.int64)
    rest = rest_factor * np.linalg.norm(pos[springs[:, 0]] - pos[springs[:, 1]], axis=1)
    ring = np.array([i in (0, rows - 1) or j in (0, cols - 1) for i, j in ij])
    n, m = len(ij), len(springs)
    ci, cj = (rows - 1) // 2, (cols - 1) // 2
    contact = 2 * (ci * (cols - 1) + cj)
    return Patch(patch_id, pos.copy(), pos.copy(), np.full(n, mass), np.full(n, home_ks), np.full(n, home_kd),
                 springs, np.full(m, ks), np.full(m, kd), rest, np.array(faces, dtype=np.int64), contact, ring,
                 np.zeros(0), cut_threshold)
