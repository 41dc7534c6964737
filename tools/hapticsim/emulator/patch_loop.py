"""Method 600 (Fig. 17) on the local patch, one call per fast-loop tick, in numpy.

Written from the patent text, independently of firmware/core, so that the two cross-check each other.

Per tick (DESIGN.md, patent [0087]-[0112]):
  1. Face tracking (block 540, [0108]-[0110]): the tool ray is tested against the current contact face
     and its node-neighbour faces (which include the edge neighbours), then against the rest of the patch;
     on the HOME positions, which [0108] allows for every technique and which keeps the decision stable
     while the face itself is being moved by the tool. No hit and the tool point above the face plane:
     contact lost ([0106]). No hit but still below: the tool is leaving the patch; the board keeps
     rendering on the last face and tells the host, which sends the next patch.
  2. Block 610: the constrained node(s). Sticky node: the face node whose home position is nearest the
     tool-mesh intersection point, re-selected every tick ([0104]). Shrink face: all three ([0099]).
     Push face: all three, at the "desired push face node locations" ([0100]) found geometrically: the
     face (current positions) is moved along the tool axis so the tool point lies on it, each node by its
     barycentric weight over the sum of squared weights, the smallest such motion.
  3. Blocks 620-635: the constrained nodes move to their targets. [0098] treats method 600 as converging
     faster than the hand moves; we take the converged step each tick, bounded by `max_node_step` so a
     jerk or a stiff patch cannot throw a node across the patch in one tick (block 645 then reports
     not-yet-converged and the next ticks finish the approach).
  4. Block 640 with the [0130] first-bullet variant: `iterations` propagation passes per tick (default 1)
     over the free patch nodes; ring nodes stay where the host put them, constrained nodes are held.
  5. Blocks 650/655: the haptic force is the net spring force (edge springs and home spring, eqs. (1)-(2))
     on the constrained node(s), evaluated in the last pass; for three nodes the mean (the patent's 1/3
     weighting, [0099] and [0101]), the sum, or the barycentric weighting. Its component along the outward
     normal of the contact face (home positions: the shrunk face has no normal of its own) is the feedback.
  6. [0112]: a cutting tool whose normal force passes the material's cutting threshold starts a cut; the
     feedback is then scaled by `cut_scale` to model the give of the tissue.

Integration (block 330 / eq. (3) family): backward Euler with the Jacobian replaced by its diagonal,
    v' = (m v + h F) / (m + h sum(kd) + h^2 sum(ks)),   x' = x + h v'.
For a node between fixed neighbours this IS backward Euler, stable for any step; explicit eq. (3) is only
stable for h < 2 sqrt(m / sum ks), which light nodes on stiff springs at 1 kHz violate by orders of magnitude.
Both converge to the same static equilibrium (F = 0), which is what the cross-checks compare.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
import numpy.typing as npt

from .geometry import FixedFaces, RayHit, face_normals
from .patch import Patch
from .springs import spring_vectors


class Technique(IntEnum):
    STICKY_NODE = 0
    SHRINK_FACE = 1
    PUSH_FACE = 2


class Combine(IntEnum):
    MEAN = 0       # [0101] "the weight provided to the force from each node is 1/3"
    SUM = 1        # total reaction of the held nodes
    WEIGHTED = 2   # b_i / sum b_j^2 of the intersection point ([0101] distance-weighted variant)


class LoopEvent(IntEnum):
    CONTACT_BEGIN = 0
    FACE_CHANGED = 1
    LEAVING_PATCH = 2
    CONTACT_LOST = 3
    CUT_START = 4
    CUT_FACE_TRANSITION = 5
    CUT_STOP = 6


@dataclass
class LoopConfig:
    dt: float = 1e-3                     # tick period (s)
    technique: Technique = Technique.STICKY_NODE
    combine: Combine = Combine.MEAN
    normal_only: bool = True             # block 655: feed back the normal component
    iterations: int = 1                  # propagation passes per tick ([0130], first bullet)
    max_node_step: float = float("inf")  # m per tick a constrained node may move
    converge_tol: float = 1e-6           # block 645 vicinity (m)
    tool_cuts: bool = False              # the tool is a cutting tool ([0111])
    cut_scale: float = 0.5               # [0112] feedback scaling once cutting
    cut_release: float = 0.8             # the cut stops below this fraction of the threshold
    capacity: tuple[int, int, int] = (64, 256, 128)  # nodes, springs, faces accepted at load
    friction_v0: float = 2e-3            # m/s: below this sliding speed friction fades out (regularised stick)


@dataclass
class TickOutput:
    force: npt.NDArray[np.float64]           # haptic force on the tool (N), before the safety stage
    normal_force: float                      # signed component along the outward normal (N)
    normal: npt.NDArray[np.float64]
    in_contact: bool
    face: int                                # current contact face (-1 when not in contact)
    intersection: npt.NDArray[np.float64]    # tool-mesh intersection point (506) on the home face
    converged: bool                          # block 645
    events: list[tuple[LoopEvent, int]] = field(default_factory=list)  # (event, face)


class PatchLoop:
    """The board's fast loop on one patch. Arrays are allocated at load; a tick only reuses them
    (numpy temporaries aside)."""

    def __init__(self, patch: Patch, config: LoopConfig | None = None) -> None:
        self.config = config or LoopConfig()
        self.load(patch)

    # ---- patch handling -------------------------------------------------------------------------
    def load(self, patch: Patch, keep_state_from: "PatchLoop | None" = None) -> None:
        patch.validate(*self.config.capacity)
        self.patch = patch
        n = patch.node_count
        # x is a view of the first n rows of xe, whose last n rows are the home positions: the home
        # springs then are ordinary springs from node i to row n + i, and one vectorised eq. (1)-(2)
        # evaluation covers edge and home springs alike.
        self.xe = np.concatenate([patch.positions.astype(np.float64), patch.homes.astype(np.float64)])
        self.x = self.xe[:n]
        self.v = np.zeros((n, 3))
        self.home = self.xe[n:]
        self.m = patch.masses.astype(np.float64)
        self.si = patch.springs[:, 0].astype(np.int64)
        self.sj = patch.springs[:, 1].astype(np.int64)
        self.ks, self.kd, self.rest = patch.spring_ks, patch.spring_kd, patch.spring_rest
        self.hks, self.hkd = patch.home_ks, patch.home_kd
        m = len(self.si)
        nodes = np.arange(n)
        self.ei = np.concatenate([self.si, nodes])
        self.ej = np.concatenate([self.sj, n + nodes])
        self.eks = np.concatenate([self.ks, self.hks])
        self.ekd = np.concatenate([self.kd, self.hkd])
        self.erest = np.concatenate([self.rest, np.zeros(n)])
        self.ring = patch.ring.astype(bool)
        self.faces = patch.faces.astype(np.int64)
        self.home_normals = face_normals(self.home, self.faces)
        # Diagonal of the stiffness and damping Jacobians (per node) for the integrator.
        self.dk = self.hks + np.bincount(self.si, self.ks, n) + np.bincount(self.sj, self.ks, n)
        self.dd = self.hkd + np.bincount(self.si, self.kd, n) + np.bincount(self.sj, self.kd, n)
        self._inv_denom_h = -1.0
        # Node-neighbour faces of each face ([0110]): faces sharing at least one node.
        share = np.zeros((len(self.faces), n), dtype=bool)
        share[np.repeat(np.arange(len(self.faces)), 3), self.faces.ravel()] = True
        self.neighbours = (share.astype(np.int32) @ share.T.astype(np.int32)) > 0
        self.home_faces = FixedFaces(self.home, self.faces)
        # Signed incidence (node x spring): the net force is one product B @ f (f on i, -f on j; a home
        # spring's far end is not a node).
        self.incidence = np.zeros((n, m + n))
        self.incidence[self.si, np.arange(m)] += 1.0
        self.incidence[self.sj, np.arange(m)] -= 1.0
        self.incidence[nodes, m + nodes] = 1.0
        # Previous lengths L(n-1) of eq. (1): start at the current lengths (no damping kick at load).
        d = self.xe[self.ej] - self.xe[self.ei]
        self.prev_len = np.sqrt(np.einsum("ij,ij->i", d, d))
        self.constrained = np.zeros(n, dtype=bool)
        self.face = -1
        self.in_contact = False
        self.leaving = False
        self.cutting = False
        self.last_force = np.zeros(3)
        self.tick_count = 0
        self.friction = patch.friction.astype(np.float64) if patch.friction.size else np.zeros(len(self.faces))
        self.prev_tool: npt.NDArray[np.float64] | None = None
        if keep_state_from is not None and keep_state_from.in_contact:
            # A new patch takes over at a tick boundary: carry the contact so there is no begin event
            # (the host hands the patch off because the tool moved, not because contact started).
            self.in_contact = True
            self.face = patch.contact_face
            self.cutting = keep_state_from.cutting

    def set_ring(self, nodes: npt.NDArray[np.int64], positions: npt.NDArray[np.float64]) -> None:
        """Ring update from the host: the far ends of the patch's outer springs move to where the host's
        whole-mesh propagation put them. Only ring nodes may be set."""
        nodes = np.asarray(nodes, dtype=np.int64)
        if np.any((nodes < 0) | (nodes >= self.x.shape[0])):
            raise ValueError(f"ring update: node index out of 0..{self.x.shape[0] - 1}: {nodes.tolist()}")
        if not np.all(self.ring[nodes]):
            bad = int(nodes[~self.ring[nodes]][0])
            raise ValueError(f"ring update: node {bad} is not a ring node of patch {self.patch.patch_id}")
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(pos)):
            raise ValueError("ring update: positions must be finite")
        self.x[nodes] = pos

    # ---- forces ---------------------------------------------------------------------------------
    def net_forces(self, h: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Net force on every patch node ([0053], [0056]): edge springs plus home spring, eqs. (1)-(2).
        Returns (forces (n, 3), spring lengths to use as L(n-1) next time)."""
        xe = self.xe
        fij, length = spring_vectors(xe.take(self.ei, axis=0), xe.take(self.ej, axis=0), self.eks, self.ekd, self.erest, self.prev_len, h)
        return self.incidence @ fij, length

    # ---- the tick -------------------------------------------------------------------------------
    def tick(self, tool_point: npt.ArrayLike, tool_axis: npt.ArrayLike) -> TickOutput:
        cfg = self.config
        px, py, pz = (float(c) for c in tool_point)  # type: ignore[union-attr]
        ax, ay, az = (float(c) for c in tool_axis)  # type: ignore[union-attr]
        an = math.sqrt(ax * ax + ay * ay + az * az)
        events: list[tuple[LoopEvent, int]] = []
        if not (math.isfinite(px + py + pz) and math.isfinite(an) and an > 0.0):
            raise ValueError(f"tool state: point {(px, py, pz)} and axis {(ax, ay, az)} must be finite, "
                             "axis non-zero")
        p = np.array((px, py, pz))
        a = np.array((ax / an, ay / an, az / an))
        self.tick_count += 1

        hit = self._track(p, a, events)
        targets: npt.NDArray[np.float64] | None = None
        weights = np.zeros(0)
        nodes = np.zeros(0, dtype=np.int64)
        if hit is not None:
            tri = self.faces[self.face]
            # Ring nodes belong to the host: a technique never moves them, even on a face that has one.
            movable = ~self.ring[tri]
            if cfg.technique == Technique.STICKY_NODE:
                dh = self.home[tri] - hit.point
                d2 = np.where(movable, np.einsum("ij,ij->i", dh, dh), np.inf)
                k = int(np.argmin(d2))
                nodes = tri[k:k + 1]
                targets = p[None, :]
                weights = np.ones(1)
            else:
                if cfg.technique == Technique.SHRINK_FACE:
                    targets = np.repeat(p[None, :], 3, axis=0)
                else:
                    targets = self._push_targets(p, a, tri)
                weights = self._combine_weights(np.array(hit.bary))
                nodes, targets, weights = tri[movable], targets[movable], weights[movable]

        # [0107]: nodes no longer constrained move freely again.
        self.constrained[:] = False
        converged = True
        if targets is not None:
            self.constrained[nodes] = True
            step = targets - self.x[nodes]
            dist = np.sqrt(np.einsum("ij,ij->i", step, step))
            limit = cfg.max_node_step
            far = dist > limit
            if far.any():
                step[far] *= (limit / dist[far])[:, None]
                converged = bool(np.all(dist - limit <= cfg.converge_tol))
            else:
                converged = True
            self.x[nodes] += step

        f = self._propagate()

        force = np.zeros(3)
        normal = np.zeros(3)
        fn = 0.0
        if nodes.size:
            normal = self._outward_normal(self.face, a)
            total = (weights[:, None] * f[nodes]).sum(axis=0)
            fn = float(total @ normal)
            force = fn * normal if cfg.normal_only else total
            force = force + self._friction(p, normal, fn)
            force = self._cut(fn, force, hit.point if hit is not None else p, events)
        else:
            self.prev_tool = None
            if self.cutting:
                self.cutting = False
                events.append((LoopEvent.CUT_STOP, self.face))
        self.last_force = force
        point = hit.point if hit is not None else np.full(3, np.nan)
        return TickOutput(force, fn, normal, self.in_contact, self.face if self.in_contact else -1, point,
                          converged, events)

    # ---- pieces of the tick ---------------------------------------------------------------------
    def _track(self, p: npt.NDArray[np.float64], a: npt.NDArray[np.float64],
               events: list[tuple[LoopEvent, int]]) -> RayHit | None:
        """Block 540 (or a contact search over the patch when not in contact). Updates face/in_contact
        and returns the hit on the home face that the technique uses, or None when nothing is held."""
        hit, t, u, v = self.home_faces.test(p, a)
        if self.in_contact:
            f = self._pick(hit, t, self.face, self.neighbours[self.face])
            if f >= 0:
                if f != self.face:
                    events.append((LoopEvent.FACE_CHANGED, f))
                    if self.cutting:
                        events.append((LoopEvent.CUT_FACE_TRANSITION, f))
                self.face = f
                self.leaving = False
                return self._hit(f, p, a, t, u, v)
            depth = float(self.home_faces.na0[self.face] - self.home_faces.n[self.face] @ p)
            if depth > 0.0:
                # Under the surface but beyond every face the board has: hold the last face (keep
                # rendering) and tell the host once.
                if not self.leaving:
                    events.append((LoopEvent.LEAVING_PATCH, self.face))
                    self.leaving = True
                q = p + depth * self.home_normals[self.face]
                return RayHit(self.face, depth, (1 / 3, 1 / 3, 1 / 3), q)
            events.append((LoopEvent.CONTACT_LOST, self.face))
            self.in_contact = False
            self.leaving = False
            return None
        f = self._pick(hit, t, self.patch.contact_face, None)
        if f < 0:
            return None
        self.in_contact = True
        self.face = f
        events.append((LoopEvent.CONTACT_BEGIN, f))
        return self._hit(f, p, a, t, u, v)

    @staticmethod
    def _pick(hit: npt.NDArray[np.bool_], t: npt.NDArray[np.float64], prefer: int,
              near: npt.NDArray[np.bool_] | None) -> int:
        """The preferred face if hit, else the nearest hit among `near`, else the nearest hit; -1: none."""
        if prefer >= 0 and hit[prefer]:
            return prefer
        for mask in ((hit & near) if near is not None else None, hit):
            if mask is not None and mask.any():
                idx = np.flatnonzero(mask)
                return int(idx[np.argmin(t[idx])])
        return -1

    @staticmethod
    def _hit(f: int, p: npt.NDArray[np.float64], a: npt.NDArray[np.float64], t: npt.NDArray[np.float64],
             u: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> RayHit:
        uf, vf, tf = float(u[f]), float(v[f]), float(t[f])
        return RayHit(f, tf, (1.0 - uf - vf, uf, vf), p + tf * a)

    def _combine_weights(self, bary: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        c = self.config.combine
        if c == Combine.SUM:
            return np.ones(3)
        if c == Combine.WEIGHTED:
            # The tool presses the face at the intersection point with barycentric coordinates b, so a tool
            # force F loads node i with b_i F. Read backwards, the tool force that best explains the node
            # forces f_i (least squares over the three) is F = sum b_i f_i / sum b_j^2: a single held vertex
            # at full weight, the total reaction (3x the mean) at the centroid, and a node with b = 0 has
            # no weight, so the force is continuous when the face changes across an edge.
            b = np.clip(bary, 0.0, None)
            return b / float(b @ b)
        return np.full(3, 1.0 / 3.0)

    def _push_targets(self, p: npt.NDArray[np.float64], a: npt.NDArray[np.float64],
                      tri: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
        """[0100] desired push face node locations: the current face moved along the tool line so its
        point on that line coincides with the tool point (the tool touches but does not penetrate)."""
        xs = self.x[tri]
        e1, e2 = xs[1] - xs[0], xs[2] - xs[0]
        nrm = np.cross(e1, e2)
        den = float(nrm @ a)
        if abs(den) < 1e-18 * max(float(nrm @ nrm), 1e-300):
            # The moved face is edge-on to the tool line: fall back to shrinking it onto the point.
            return np.repeat(p[None, :], 3, axis=0)
        t = float(nrm @ (xs[0] - p)) / den            # the line p + t a meets the face plane
        q = p + t * a
        # Barycentric coordinates of q in the current face (may lie slightly outside after sliding).
        d = q - xs[0]
        d00, d01, d11 = e1 @ e1, e1 @ e2, e2 @ e2
        d20, d21 = d @ e1, d @ e2
        den2 = d00 * d11 - d01 * d01
        bv = (d11 * d20 - d01 * d21) / den2
        bw = (d00 * d21 - d01 * d20) / den2
        b = np.clip(np.array([1.0 - bv - bw, bv, bw]), 0.0, 1.0)
        b /= b.sum()
        w = b / float(b @ b)
        return xs + w[:, None] * (p - q)[None, :]

    def _propagate(self) -> npt.NDArray[np.float64]:
        """Block 640, `iterations` passes; returns the net forces of the last pass (blocks 650)."""
        cfg = self.config
        passes = max(1, cfg.iterations)
        h = cfg.dt / passes
        if h != self._inv_denom_h:
            self._inv_denom = 1.0 / (self.m + h * self.dd + h * h * self.dk)
            self._inv_denom_h = h
        free = (~(self.ring | self.constrained)).astype(np.float64)
        scale = (free * self._inv_denom)[:, None]
        mass = self.m[:, None]
        f = self.v
        for _ in range(passes):
            f, self.prev_len = self.net_forces(h)
            self.v = (mass * self.v + h * f) * scale   # held and ring nodes get zero velocity
            self.x += h * self.v
        return f

    def _friction(self, p: npt.NDArray[np.float64], normal: npt.NDArray[np.float64], fn: float) -> npt.NDArray[np.float64]:
        """[0130] fifth bullet: Coulomb friction from the face's coefficient while the tool slides, opposing
        the tangential tool velocity, |F_t| = mu * max(F_n, 0). Below `friction_v0` the magnitude scales
        with the speed (a regularised stick), so a tool at rest feels none and encoder noise cannot make
        the force chatter between directions."""
        prev, self.prev_tool = self.prev_tool, p.copy()
        mu = float(self.friction[self.face]) if self.face >= 0 else 0.0
        if prev is None or mu <= 0.0 or fn <= 0.0:
            return np.zeros(3)
        v = (p - prev) / self.config.dt
        vt = v - float(v @ normal) * normal
        speed = float(np.sqrt(vt @ vt))
        if speed <= 0.0:
            return np.zeros(3)
        scale = min(1.0, speed / self.config.friction_v0)
        return -(mu * fn * scale / speed) * vt

    def _outward_normal(self, face: int, a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        n = self.home_normals[face]
        return n if float(n @ a) >= 0.0 else -n

    def _cut(self, fn: float, force: npt.NDArray[np.float64], point: npt.NDArray[np.float64],
             events: list[tuple[LoopEvent, int]]) -> npt.NDArray[np.float64]:
        cfg, thr = self.config, self.patch.cut_threshold
        if not cfg.tool_cuts or thr <= 0.0:
            return force
        if not self.cutting and fn > thr:
            self.cutting = True
            self.cut_point = point.copy()
            events.append((LoopEvent.CUT_START, self.face))
        elif self.cutting and fn < cfg.cut_release * thr:
            self.cutting = False
            events.append((LoopEvent.CUT_STOP, self.face))
        return force * cfg.cut_scale if self.cutting else force
