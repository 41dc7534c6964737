"""Method 600 (Fig. 17) on the local patch, one call per fast-loop tick, in numpy.

Written from the patent text, independently of firmware/core, so that the two cross-check each other.

Per tick (DESIGN.md, patent [0087]-[0112]):
  1. Face tracking (block 540, [0108]-[0110]): the tool ray is tested against the current contact face
     and its node-neighbour faces (which include the edge neighbours), then against the rest of the patch;
     on the HOME positions, which [0108] allows for every technique and which keeps the decision stable
     while the face itself is being moved by the tool. No hit and the tool point above the face plane:
     contact lost ([0106]). No hit but still below: the tool is leaving the patch; the board keeps
     rendering on the last face and tells the host, which sends the next patch. Push face then picks
     its face and weights on the CURRENT positions (`push_on_current`, as the firmware board does): the
     axis line through the moved face, current face first, then edge, then node neighbours.
  2. Block 610: the constrained node(s). Sticky node: the face node whose home position is nearest the
     tool-mesh intersection point, re-selected every tick ([0104]); a ring node only if the face has
     no other. Shrink face: all three ([0099]). Push face: all three, at the "desired push face node
     locations" ([0100]) read as the least-energy patch with the face point of the intersection's
     barycentric weights b on the tool point; one constrained step of it per tick (`_push_targets`).
     A ring node of the contact face (a face at the patch border) is held like the others.
  3. Blocks 620-635: the constrained nodes move to their targets. [0098] treats method 600 as converging
     faster than the hand moves; we take the converged step each tick, bounded by `max_node_step` so a
     jerk or a stiff patch cannot throw a node across the patch in one tick (block 645 then reports
     not-yet-converged and the next ticks finish the approach).
  4. Block 640 with the [0130] first-bullet variant: `iterations` propagation passes per tick (default 1)
     over the free patch nodes; ring nodes stay where the host put them, constrained nodes are held. On a
     tick where the held set changes (a new sticky node, a new face) or a held node jumps, blocks
     640/645 first run to convergence (`_settle`, static relaxation passes), so the force does not spike
     or dip while the one-pass dynamics would catch up over tens of ticks.
  5. Blocks 650/655: the haptic force is the net spring force (edge springs and home spring, eqs. (1)-(2))
     on the constrained node(s), evaluated in the last pass; for three nodes the mean (the patent's 1/3
     weighting, [0099] and [0101]), the sum, or the barycentric weighting. [0095]: its component along the
     outward normal of the contact face (home positions: the shrunk face has no normal of its own), rendered
     along that normal, is the feedback (`ForceRendering.NORMAL`, the default); `ForceRendering.VECTOR`
     renders the whole net spring force, tangential part included. Friction is added to either.
  6. [0112]: a cutting tool whose normal force passes the material's cutting threshold starts a cut; the
     feedback is then scaled by the patch's `cut_keep` to model the give of the tissue. [0117]: the cut stops
     when the force falls below `cut_release` of the threshold (1: the threshold itself) or contact ends.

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

from .geometry import FixedFaces, RayHit, closest_point_weights, face_normals, ray_triangles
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


class ForceRendering(IntEnum):
    """Block 655: what the hand feels of the net spring force (the firmware core's ForceRendering, same values)."""
    NORMAL = 0   # [0095]: the normal component, along the contact face's outward normal
    VECTOR = 1   # the whole net spring force, tangential part included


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
    rendering: ForceRendering = ForceRendering.NORMAL  # block 655 ([0095]): the normal component, or the vector
    iterations: int = 1                  # propagation passes per tick ([0130], first bullet)
    max_node_step: float = float("inf")  # m per tick a constrained node may move
    converge_tol: float = 1e-6           # block 645 vicinity (m)
    tool_cuts: bool = False              # the tool is a cutting tool ([0111])
    capacity: tuple[int, int, int] = (64, 256, 128)  # nodes, springs, faces accepted at load
    friction_v0: float = 2e-3            # m/s: below this sliding speed friction fades out (regularised stick)
    # Push face chooses its contact face on the current (deformed) positions, as the firmware board does;
    # False: on home, like the other techniques ([0108] allows both). On home the constrained equilibrium
    # is a function of the tool position alone; on current it also depends on the path (where on the
    # moved face the tool came to rest).
    push_on_current: bool = True
    # Convergence on hand-over ticks (see PatchLoop._settle): static passes when the held set changes or
    # a held node moves more than settle_step in one tick. 0 passes: off (the plain dynamic loop).
    settle_passes: int = 40
    settle_step: float = 1e-4
    settle_omega: float = 0.9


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
    # Barycentric weights of the intersection point on the contact face (home, or the moved face for push
    # face on current positions); NaN when not in contact.
    intersection_bary: tuple[float, float, float] = (math.nan, math.nan, math.nan)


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
        # [0130]: the spring law of the whole patch (springs.py's exponent; 1 is Hooke's law).
        self.power = float(patch.spring_power) if patch.spring_power > 0.0 else 1.0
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
        shared = share.astype(np.int32) @ share.T.astype(np.int32)
        self.neighbours = shared > 0
        self.edge_neighbours = shared == 2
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
        self._no_kd = np.zeros_like(self.ekd)
        self.constrained = np.zeros(n, dtype=bool)
        self._held: tuple[int, ...] = ()
        self.face = -1
        self.in_contact = False
        self.leaving = False
        self.cutting = False
        self.last_force = np.zeros(3)
        self.tick_count = 0
        self.friction = patch.friction.astype(np.float64) if patch.friction.size else np.zeros(len(self.faces))
        self.prev_tool: npt.NDArray[np.float64] | None = None
        if keep_state_from is not None:
            self.take_over(keep_state_from)

    def take_over(self, old: "PatchLoop", shift: npt.ArrayLike = (0.0, 0.0, 0.0)) -> None:
        """A new patch takes over from `old` at a tick boundary (the firmware's PatchStore::take_pending): while
        the tool is in contact the contact and the cut carry over (the host hands the patch off because the tool
        moved, not because contact started), and the free nodes the two patches share (by host id) keep the
        board's positions and velocities, which are newer than the host's copy. While free, the host's copy is
        the newer one: nothing is carried. `shift` takes the old patch's frame into the new one's (old origin -
        new origin: each patch's positions are relative to its own origin)."""
        if not old.in_contact:
            return
        self.in_contact = True
        self.face = self.patch.contact_face
        self.cutting = old.cutting
        if self.cutting:
            self.cut_point = old.cut_point
        d_frame = np.asarray(shift, dtype=np.float64)
        new_ids, old_ids = self.patch.node_id_array(), old.patch.node_id_array()
        where = {int(v): k for k, v in enumerate(old_ids) if v >= 0 and not old.ring[k]}
        for j, v in enumerate(new_ids):
            k = where.get(int(v), -1) if v >= 0 and not self.ring[j] else -1
            if k >= 0:
                self.x[j] = old.x[k] + d_frame
                self.v[j] = old.v[k]
        d = self.xe[self.ej] - self.xe[self.ei]
        self.prev_len = np.sqrt(np.einsum("ij,ij->i", d, d))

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
        fij, length = spring_vectors(xe.take(self.ei, axis=0), xe.take(self.ej, axis=0), self.eks, self.ekd, self.erest,
                                     self.prev_len, h, self.power)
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
        tool = p  # friction follows the tool itself
        if hit is not None and self.leaving:
            # The tool's depth under the last face's nearest point (rendering continues on it), as the board does.
            p = hit.point - hit.t * self.home_normals[self.face]
        targets: npt.NDArray[np.float64] | None = None
        weights = np.zeros(0)
        nodes = np.zeros(0, dtype=np.int64)
        if hit is not None:
            tri = self.faces[self.face]
            # A face that reaches the ring (the tool about to leave the patch, the host about to hand off
            # the next one): its ring node is held like the others, so the force does not step when the face
            # changes; the host's ring updates move it back where its whole-mesh propagation has it until the
            # new patch arrives. (The firmware core moves no ring node under push face: it gives the ring
            # node's share of the constraint its free neighbours' compliance instead.)
            if cfg.technique == Technique.STICKY_NODE:
                dh = self.home[tri] - hit.point
                # A ring node's force is not known on the board: it is chosen only if the face has no other.
                d2 = np.einsum("ij,ij->i", dh, dh) + np.where(self.ring[tri], 1e30, 0.0)
                k = int(np.argmin(d2))
                nodes = tri[k:k + 1]
                targets = p[None, :]
                weights = np.ones(1)
            else:
                if cfg.technique == Technique.SHRINK_FACE:
                    targets = np.repeat(p[None, :], 3, axis=0)
                else:
                    targets = self._push_targets(p, np.array(hit.bary), tri)
                weights = self._combine_weights(np.array(hit.bary))
                nodes = tri
                ring = self.ring[tri]
                if cfg.technique == Technique.SHRINK_FACE and ring.any() and not ring.all():
                    # The ring node's own force is not known on the board (its springs beyond the patch
                    # are the host's), so the combination runs over the board nodes, renormalised, and
                    # the force does not step when the tool slides onto such a face. Push face needs
                    # no such care: its node forces are shares b_i of one force within the patch.
                    w = np.where(ring, 0.0, weights)
                    weights = w * (weights.sum() / w.sum()) if w.sum() > 0.0 else w

        # [0107]: nodes no longer constrained move freely again.
        held = tuple(nodes.tolist())
        changed, self._held = held != self._held, held
        self.constrained[:] = False
        converged = True
        jump = 0.0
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
            jump = float(np.minimum(dist, limit).max()) if dist.size else 0.0
        if cfg.settle_passes > 0 and (jump > cfg.settle_step or changed):
            self._settle()

        f = self._propagate()

        force = np.zeros(3)
        normal = np.zeros(3)
        fn = 0.0
        if nodes.size:
            normal = self._outward_normal(self.face, a)
            total = weights @ (self._return_forces(nodes) if self.patch.return_scale > 0.0 else f[nodes])
            fn = float(total @ normal)
            force = total if cfg.rendering == ForceRendering.VECTOR else fn * normal
            force = force + self._friction(tool, normal, fn)
            force = self._cut(fn, force, hit.point if hit is not None else p, events)
        else:
            self.prev_tool = None
            if self.cutting:
                self.cutting = False
                events.append((LoopEvent.CUT_STOP, self.face))
        self.last_force = force
        point = hit.point if hit is not None else np.full(3, np.nan)
        bary = hit.bary if hit is not None else (math.nan, math.nan, math.nan)
        return TickOutput(force, fn, normal, self.in_contact, self.face if self.in_contact else -1, point,
                          converged, events, bary)

    # ---- pieces of the tick ---------------------------------------------------------------------
    def _track(self, p: npt.NDArray[np.float64], a: npt.NDArray[np.float64],
               events: list[tuple[LoopEvent, int]]) -> RayHit | None:
        """Block 540 (or a contact search over the patch when not in contact). Updates face/in_contact
        and returns the hit on the home face that the technique uses, or None when nothing is held."""
        hit, t, u, v = self.home_faces.test(p, a)
        if self.in_contact:
            f = self._pick(hit, t, self.face, self.neighbours[self.face])
            if f >= 0:
                rh = self._hit(f, p, a, t, u, v)
                if self.config.technique == Technique.PUSH_FACE and self.config.push_on_current:
                    rh = self._on_current(p, a, self.face) or rh
                    f = rh.face
                if f != self.face:
                    events.append((LoopEvent.FACE_CHANGED, f))
                    if self.cutting:
                        events.append((LoopEvent.CUT_FACE_TRANSITION, f))
                self.face = f
                self.leaving = False
                return rh
            depth = float(self.home_faces.na0[self.face] - self.home_faces.n[self.face] @ p)
            if depth > 0.0:
                # Under the surface but beyond every face the board has: hold the last face (keep
                # rendering) and tell the host once.
                if not self.leaving:
                    events.append((LoopEvent.LEAVING_PATCH, self.face))
                    self.leaving = True
                # The tool's depth under the face's nearest point (home), where it crossed the border: the
                # technique would otherwise drag the face sideways by the tool's distance from it.
                tri = self.home[self.faces[self.face]]
                w = closest_point_weights(p, tri[0], tri[1], tri[2])
                q = w[0] * tri[0] + w[1] * tri[1] + w[2] * tri[2]
                return RayHit(self.face, depth, w, q)
            events.append((LoopEvent.CONTACT_LOST, self.face))
            self.in_contact = False
            self.leaving = False
            return None
        f = self._pick(hit, t, self.patch.contact_face, None)
        if f < 0:
            return None
        rh = self._hit(f, p, a, t, u, v)
        if self.config.technique == Technique.PUSH_FACE and self.config.push_on_current:
            rh = self._on_current(p, a, f) or rh
        self.in_contact = True
        self.face = rh.face
        events.append((LoopEvent.CONTACT_BEGIN, rh.face))
        return rh

    def _on_current(self, p: npt.NDArray[np.float64], a: npt.NDArray[np.float64], start: int,
                    reach: float = 1.0) -> RayHit | None:
        """Push face chooses its face on the CURRENT positions ([0108] allows it): the tool stays on the
        moved face, so the line along the axis, in both directions (within `reach`), through the deformed
        face decides. The face `start` if the line passes through it, else its edge neighbours, else its
        node neighbours (the nearest along the line within a class); None: no deformed face is hit, and
        the home decision stands. Whether contact continues at all is decided on home ([0108])."""
        for mask in (None, self.edge_neighbours[start], self.neighbours[start]):
            cand = np.array([start]) if mask is None else np.flatnonzero(mask)
            tri = self.faces[cand]
            x = self.x
            hit, t, u, v = ray_triangles(p, a, x[tri[:, 0]], x[tri[:, 1]], x[tri[:, 2]])
            hit &= np.abs(t) <= reach
            if hit.any():
                idx = np.flatnonzero(hit)
                k = int(idx[np.argmin(np.abs(t[idx]))])
                uf, vf, tf = float(u[k]), float(v[k]), float(t[k])
                return RayHit(int(cand[k]), tf, (1.0 - uf - vf, uf, vf), p + tf * a)
        return None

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

    def _push_targets(self, p: npt.NDArray[np.float64], bary: npt.NDArray[np.float64],
                      tri: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
        """[0100] desired push face node locations, read as: the three face nodes at the least-energy
        position of the patch under the constraint that the face point with the intersection point's
        barycentric weights b lies on the tool point, sum_i b_i x_i = p ("touches but does not
        penetrate", [0089]). The constraint's multiplier L is the force the tool puts on the face; at the
        solution each node carries its share, F_i = -b_i L, so the barycentric combination
        sum b_i F_i / sum b_j^2 is exactly the tool force and a node whose weight reaches 0 at an edge
        is at its free equilibrium when the face changes (no force step).

        One step of that constrained problem per tick, with each node's stiffness replaced by the sum k_i
        of its spring constants (an isotropic upper bound of its tangent stiffness, so the step never
        overshoots): minimise sum_i (k_i/2 |d_i|^2 - F_i . d_i) subject to sum_i b_i (x_i + d_i) = p,
            d_i = (F_i + b_i L) / k_i,   L = (p - sum b_i x_i - sum b_i F_i / k_i) / sum b_i^2 / k_i.
        F_i are the elastic net spring forces at the current positions (the damping of eq. (1) is left
        out: it answers the face's own jump of the last tick and would feed it back). Repeated every tick
        with the propagation in between, it converges to the
        constrained equilibrium (the fixed point d = 0 is F_i = -b_i L with the constraint met)."""
        xs = self.x[tri]
        f = self._elastic_forces()[tri]
        inv_k = 1.0 / np.maximum(self.dk[tri], 1e-300)
        b = np.clip(bary, 0.0, None)
        b = b / b.sum()
        den = float(b * b @ inv_k)
        lam = (p - b @ xs - (b * inv_k) @ f) / den
        return xs + inv_k[:, None] * (f + b[:, None] * lam[None, :])

    def _elastic_forces(self) -> npt.NDArray[np.float64]:
        """Net elastic spring force (edge and home springs, no damping) on every node at the current positions."""
        xe = self.xe
        fij, _ = spring_vectors(xe.take(self.ei, axis=0), xe.take(self.ej, axis=0), self.eks, self._no_kd, self.erest,
                                self.prev_len, 1.0, self.power)
        return self.incidence @ fij

    def _return_forces(self, nodes: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
        """Claims 10-12, 40-44: the feedback force on the held nodes from the return half-springs, which point back
        at them with return_scale times each forward spring's constants, plus the home spring (claim 44); elastic,
        as the board's feedback. The forward springs still move the patch."""
        xe = self.xe
        fij, _ = spring_vectors(xe.take(self.ei, axis=0), xe.take(self.ej, axis=0), self.eks, self._no_kd, self.erest,
                                self.prev_len, 1.0, self.power)
        m = len(self.si)
        edges = self.incidence[nodes, :m] @ fij[:m]
        home = self.incidence[nodes, m:] @ fij[m:]
        return home + self.patch.return_scale * edges

    def _settle(self) -> None:
        """Blocks 640/645 run to convergence on the ticks where the held set changes ([0104] a new sticky
        node, [0107] a new face) or a held node jumps: static relaxation passes of the free nodes
        (x += omega F / k, F the elastic net force, k the sum of the node's spring constants) until no
        node moves more than `converge_tol`, at most `settle_passes`. Without it the dynamic one-pass
        propagation leaves the neighbours where the old held node had them, and the new held node's
        springs are stretched for tens of ticks: a force spike at every sticky-node hand-over and a dip
        (even a sign change) at shrink-face face changes. The free nodes then start again from rest."""
        cfg = self.config
        free = ~(self.ring | self.constrained)
        gain = np.where(free, cfg.settle_omega / np.maximum(self.dk, 1e-300), 0.0)[:, None]
        for _ in range(cfg.settle_passes):
            move = gain * self._elastic_forces()
            self.x += move
            if float(np.abs(move).max()) <= cfg.converge_tol:
                break
        self.v[free] = 0.0
        d = self.xe[self.ej] - self.xe[self.ei]
        self.prev_len = np.sqrt(np.einsum("ij,ij->i", d, d))  # the settle is not a velocity: no damping kick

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
        elif self.cutting and fn < self.patch.cut_release * thr:
            self.cutting = False
            events.append((LoopEvent.CUT_STOP, self.face))
        return force * self.patch.cut_keep if self.cutting else force
