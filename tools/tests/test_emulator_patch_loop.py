"""The emulator's own numpy patch loop (method 600 on the local patch) against closed forms and
invariants: spring law, the three techniques, face tracking, leaving contact, cutting, stiff cases."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hapticsim.emulator.geometry import closest_point_weights
from hapticsim.emulator.patch import Patch, PatchError, grid_patch
from hapticsim.emulator.patch_loop import Combine, ForceRendering, LoopConfig, LoopEvent, PatchLoop, Technique
from hapticsim.emulator.springs import spring_vectors

UP = np.array([0.0, 0.0, 1.0])


def fan_patch(k: int = 6, radius: float = 0.01, ks: float = 300.0, home_ks: float = 40.0, rest: float = 0.01,
              kd: float = 0.3) -> Patch:
    """One free node at the origin, k ring nodes around it: the sticky node's springs all end on fixed
    nodes, so its force has a closed form."""
    ang = 2 * np.pi * np.arange(k) / k
    ring = np.c_[radius * np.cos(ang), radius * np.sin(ang), np.zeros(k)]
    pos = np.vstack([[0.0, 0.0, 0.0], ring])
    springs = np.array([[0, i + 1] for i in range(k)], dtype=np.int64)
    faces = np.array([[0, i + 1, (i + 1) % k + 1] for i in range(k)], dtype=np.int64)
    n = k + 1
    return Patch(7, pos.copy(), pos.copy(), np.full(n, 0.002), np.r_[home_ks, np.zeros(k)],
                 np.r_[0.1, np.zeros(k)], springs, np.full(k, ks), np.full(k, kd), np.full(k, rest), faces, 0,
                 np.r_[False, np.ones(k, dtype=bool)])


def press(loop: PatchLoop, point: np.ndarray, ticks: int, axis: np.ndarray = UP):
    out = None
    for _ in range(ticks):
        out = loop.tick(point, axis)
    return out


def centre(p: Patch) -> np.ndarray:
    return p.homes[p.faces[p.contact_face]].mean(axis=0)


def test_zero_length_spring_has_zero_force_not_nan() -> None:
    x = np.zeros((2, 3))
    f, length = spring_vectors(x, x.copy(), np.full(2, 1e3), np.full(2, 1.0), np.zeros(2), np.zeros(2), 1e-3)
    assert np.all(f == 0.0) and np.all(length == 0.0)


def test_damping_opposes_lengthening() -> None:
    xi = np.zeros((1, 3))
    xt = np.array([[0.02, 0.0, 0.0]])
    # Spring at rest length but lengthening: the damper must pull the ends together (towards xt).
    f, _ = spring_vectors(xi, xt, np.array([100.0]), np.array([2.0]), np.array([0.02]), np.array([0.019]), 1e-3)
    assert f[0, 0] > 0.0
    f2, _ = spring_vectors(xi, xt, np.array([100.0]), np.array([2.0]), np.array([0.02]), np.array([0.021]), 1e-3)
    assert f2[0, 0] < 0.0


@pytest.mark.parametrize("depth", [1e-4, 2e-3, 8e-3])
def test_sticky_node_force_matches_closed_form(depth: float) -> None:
    p = fan_patch()
    loop = PatchLoop(p, LoopConfig(technique=Technique.STICKY_NODE))
    tool = np.array([0.001, 0.0005, -depth])
    out = press(loop, tool, 400)
    # Independent closed form of eqs. (1)-(2) at rest (damping term zero): ring springs plus home spring.
    expect = np.zeros(3)
    for r in p.homes[1:]:
        d = r - tool
        length = np.linalg.norm(d)
        expect += 300.0 * (length - 0.01) * d / length
    expect += 40.0 * (p.homes[0] - tool)
    assert out is not None and out.in_contact
    assert loop.x[0] == pytest.approx(tool, abs=1e-15)  # the sticky node sits on the tool point ([0087])
    assert out.normal_force == pytest.approx(expect[2], rel=1e-9)
    assert out.force == pytest.approx(np.array([0.0, 0.0, expect[2]]), abs=1e-12)
    assert out.normal_force > 0.0  # pressing in, the tissue pushes the tool out


def test_full_vector_when_rendering_the_vector() -> None:
    p = fan_patch()
    loop = PatchLoop(p, LoopConfig(rendering=ForceRendering.VECTOR))
    out = press(loop, np.array([0.002, 0.0, -0.003]), 50)
    assert abs(out.force[0]) > 0.0  # the tangential part is kept
    assert out.force[2] == pytest.approx(out.normal_force)


def test_normal_rendering_has_no_tangential_part() -> None:
    """[0095] by default: the same press beside the node renders its normal component along the outward normal,
    the tangential part of the net spring force (which the vector rendering keeps) reaches no motor."""
    point = np.array([0.002, 0.0, -0.003])
    normal = press(PatchLoop(fan_patch()), point, 50)
    vector = press(PatchLoop(fan_patch(), LoopConfig(rendering=ForceRendering.VECTOR)), point, 50)
    assert LoopConfig().rendering == ForceRendering.NORMAL
    n = normal.normal
    assert np.linalg.norm(vector.force - (vector.force @ n) * n) > 0.1 * abs(vector.normal_force)
    assert np.linalg.norm(normal.force - (normal.force @ n) * n) < 1e-12
    assert normal.force @ n == pytest.approx(vector.normal_force, rel=1e-12)
    assert normal.normal_force == pytest.approx(vector.normal_force, rel=1e-12)


@pytest.mark.parametrize("technique", list(Technique))
def test_equilibrium_free_nodes_carry_no_net_force(technique: Technique) -> None:
    p = grid_patch(rows=6, cols=6, ks=200.0, home_ks=30.0)
    loop = PatchLoop(p, LoopConfig(technique=technique, iterations=8))
    out = press(loop, centre(p) - 0.004 * UP, 700)
    f, _ = loop.net_forces(loop.config.dt)
    free = ~(loop.ring | loop.constrained)
    assert out.in_contact and out.converged
    assert np.abs(f[free]).max() < 1e-3 * abs(out.normal_force)
    assert out.normal_force > 0.05


def test_shrink_face_puts_all_three_nodes_on_the_tool_point() -> None:
    p = grid_patch()
    loop = PatchLoop(p, LoopConfig(technique=Technique.SHRINK_FACE))
    tool = centre(p) - 0.002 * UP
    press(loop, tool, 20)
    assert np.allclose(loop.x[p.faces[loop.face]], tool, atol=1e-15)


def test_push_face_touches_without_penetrating() -> None:
    """[0100] read as the least-energy patch with the face point of weights b on the tool point: at
    convergence the tool point lies on the moved face at those weights, and the face nodes carry the
    shares b_i of one point force (F_i = -b_i L), so the barycentric combination is that force L."""
    p = grid_patch()
    loop = PatchLoop(p, LoopConfig(technique=Technique.PUSH_FACE, combine=Combine.WEIGHTED, iterations=8,
                                   push_on_current=False))
    tool = centre(p) + np.array([0.001, -0.0005, -0.003])
    out = press(loop, tool, 1500)
    tri_nodes = p.faces[loop.face]
    tri = loop.x[tri_nodes]
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    assert abs(np.dot(tool - tri[0], n / np.linalg.norm(n))) < 1e-9  # tool point on the moved face
    b = np.array(out.intersection_bary)
    assert np.allclose(b @ tri, tool, atol=1e-9)  # ... at the intersection point's weights
    f = loop._elastic_forces()[tri_nodes]
    lam = -(b @ f) / (b @ b)  # the tool force on the face, least squares over the three
    assert np.allclose(f, -b[:, None] * lam[None, :], atol=1e-6 * np.linalg.norm(lam))
    assert out.normal_force > 0.0
    assert out.normal_force == pytest.approx(float(-lam @ out.normal), rel=1e-4)
    # Not a geometric move along the axis: the nodes also move sideways.
    assert np.abs(tri[:, :2] - p.homes[tri_nodes][:, :2]).max() > 1e-5


def test_push_face_stiff_light_patch_converges_without_oscillation() -> None:
    p = grid_patch(rows=7, cols=7, ks=1e6, kd=0.0, home_ks=1e5, home_kd=0.0, mass=1e-5)
    loop = PatchLoop(p, LoopConfig(technique=Technique.PUSH_FACE, combine=Combine.WEIGHTED))
    tool = centre(p) - 0.008 * UP
    hist = [press(loop, tool, 1).normal_force for _ in range(800)]
    assert all(math.isfinite(h) for h in hist) and np.all(np.isfinite(loop.x))
    tail = np.array(hist[-100:])
    assert tail.min() > 0.0 and tail.std() < 1e-3 * tail.mean()
    assert np.all(np.abs(np.diff(tail)) <= 1e-3 * tail.mean())


def test_combine_weights_sum_is_three_times_mean() -> None:
    forces = {}
    for c in (Combine.MEAN, Combine.SUM):
        p = grid_patch()
        loop = PatchLoop(p, LoopConfig(technique=Technique.SHRINK_FACE, combine=c))
        forces[c] = press(loop, centre(p) - 0.003 * UP, 500).normal_force
    assert forces[Combine.SUM] == pytest.approx(3.0 * forces[Combine.MEAN], rel=1e-9)


def test_sticky_node_approach_is_bounded_and_converges() -> None:
    p = grid_patch()
    loop = PatchLoop(p, LoopConfig(max_node_step=1e-3))
    tool = centre(p) - 0.0055 * UP
    outs = [loop.tick(tool, UP) for _ in range(10)]
    k = loop.constrained.nonzero()[0][0]
    steps = math.ceil(np.linalg.norm(tool - p.homes[k]) / 1e-3)  # the node starts at home, 1 mm per tick
    assert steps >= 6
    assert not outs[0].converged  # block 645 says not yet
    first_done = next(i for i, o in enumerate(outs) if o.converged)
    assert first_done == steps - 1
    assert loop.x[k] == pytest.approx(tool, abs=1e-12)


def test_stiff_light_patch_stays_finite_and_settles() -> None:
    # 1e6 N/m springs on 10 mg nodes at 1 kHz: explicit eq. (3) would need dt < 6 us.
    p = grid_patch(rows=7, cols=7, ks=1e6, kd=0.0, home_ks=1e5, home_kd=0.0, mass=1e-5)
    loop = PatchLoop(p, LoopConfig(technique=Technique.SHRINK_FACE))
    tool = centre(p) - 0.01 * UP  # 10 mm: deep for a 10 mm grid
    hist = [press(loop, tool, 1).normal_force for _ in range(600)]
    assert all(math.isfinite(h) for h in hist)
    assert np.all(np.isfinite(loop.x))
    tail = np.array(hist[-50:])
    assert tail.std() < 1e-6 * abs(tail.mean())  # settled, no oscillation left
    assert np.abs(loop.x - p.homes).max() < 0.02  # nothing flew off


def slide_jump(technique: Technique, combine: Combine) -> tuple[float, set[int], list[LoopEvent]]:
    """Largest tick-to-tick change of the normal force while sliding 8 mm at 20 mm/s, 3 mm deep, as a
    fraction of the mean force; with the faces visited and the events seen."""
    p = grid_patch(rows=8, cols=8)
    loop = PatchLoop(p, LoopConfig(technique=technique, combine=combine, iterations=4))
    start = centre(p) - 0.003 * UP
    press(loop, start, 500)
    faces, forces, events = set(), [], []
    for k in range(400):
        out = loop.tick(start + np.array([k * 0.02e-3, 0.0, 0.0]), UP)
        faces.add(out.face)
        forces.append(out.normal_force)
        events += [e for e, _ in out.events]
    return float(np.abs(np.diff(forces)).max() / np.mean(forces)), faces, events


@pytest.mark.parametrize("technique,combine", [(Technique.STICKY_NODE, Combine.MEAN),
                                               (Technique.PUSH_FACE, Combine.WEIGHTED)])
def test_sliding_changes_face_and_force_stays_continuous(technique: Technique, combine: Combine) -> None:
    jump, faces, events = slide_jump(technique, combine)
    assert len(faces) >= 3 and LoopEvent.FACE_CHANGED in events
    assert jump < 0.03


def test_push_face_mean_is_a_third_of_the_weighted_force_and_both_are_continuous() -> None:
    # At the push face fixed point the node forces are F_i = -b_i L and sum b_i = 1, so the patent's 1/3
    # average ([0101]) is L / 3 and the barycentric combination is L: both are continuous across edges.
    mean_jump, _, _ = slide_jump(Technique.PUSH_FACE, Combine.MEAN)
    weighted_jump, _, _ = slide_jump(Technique.PUSH_FACE, Combine.WEIGHTED)
    assert mean_jump < 0.05 and weighted_jump < 0.02
    forces = {}
    for c in (Combine.MEAN, Combine.WEIGHTED):
        p = grid_patch(rows=8, cols=8)
        loop = PatchLoop(p, LoopConfig(technique=Technique.PUSH_FACE, combine=c, iterations=8, push_on_current=False))
        forces[c] = press(loop, centre(p) + np.array([0.0012, 0.0007, -0.003]), 1500).normal_force
    assert forces[Combine.WEIGHTED] == pytest.approx(3.0 * forces[Combine.MEAN], rel=1e-3)


def test_lift_off_loses_contact_and_frees_the_nodes() -> None:
    p = grid_patch()
    loop = PatchLoop(p, LoopConfig(technique=Technique.SHRINK_FACE, iterations=2))
    tool = centre(p) - 0.003 * UP
    press(loop, tool, 200)
    out = loop.tick(tool + 0.01 * UP, UP)
    assert (LoopEvent.CONTACT_LOST, out.events[0][1]) == out.events[0]
    assert not out.in_contact and out.face == -1 and not loop.constrained.any()
    assert np.all(out.force == 0.0)
    press(loop, tool + 0.01 * UP, 3000)
    assert np.abs(loop.x - p.homes).max() < 1e-6  # [0106]/[0107]: the freed nodes relax home


def test_leaving_the_patch_is_reported_once_and_contact_kept() -> None:
    p = grid_patch()
    loop = PatchLoop(p, LoopConfig())
    press(loop, centre(p) - 0.002 * UP, 10)
    outside = np.array([0.08, 0.02, -0.002])  # below the surface plane, beyond every patch face
    outs = [loop.tick(outside, UP) for _ in range(3)]
    leaving = [e for o in outs for e, _ in o.events if e == LoopEvent.LEAVING_PATCH]
    assert len(leaving) == 1
    assert all(o.in_contact for o in outs)


@pytest.mark.parametrize("technique", [Technique.STICKY_NODE, Technique.SHRINK_FACE, Technique.PUSH_FACE])
def test_leaving_the_patch_renders_at_the_border_not_after_the_tool(technique: Technique) -> None:
    """Beyond every face the loop renders at the tool's depth under the last face's nearest point (as the
    board's core does): a slide far past the patch keeps the force it had where it crossed the border."""
    p = grid_patch()
    loop = PatchLoop(p, LoopConfig(technique=technique))
    start = centre(p) - 0.002 * UP
    last_inside = 0.0
    beyond = 0.0
    for k in range(400):
        tool = start + np.array([0.0002 * k, 0.0, 0.0])
        out = loop.tick(tool, UP)
        assert out.in_contact
        if not loop.leaving:
            last_inside = float(np.linalg.norm(out.force))
        else:
            beyond = max(beyond, float(np.linalg.norm(out.force)))
    assert loop.leaving, "the slide never left the patch"
    assert last_inside > 0.0
    assert beyond < 1.5 * last_inside, (technique, beyond, last_inside)


def test_closest_point_weights_match_the_core_regions() -> None:
    a, b, c = np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    assert closest_point_weights(np.array([-1.0, -1, 0.3]), a, b, c) == (1.0, 0.0, 0.0)
    assert closest_point_weights(np.array([0.5, -2, -0.1]), a, b, c) == pytest.approx((0.5, 0.5, 0.0))
    assert closest_point_weights(np.array([1.0, 1, 0]), a, b, c) == pytest.approx((0.0, 0.5, 0.5))
    assert closest_point_weights(np.array([0.2, 0.3, 0.5]), a, b, c) == pytest.approx((0.5, 0.2, 0.3))
    # Two equal vertices: finite weights, the point of the one edge left.
    for x in ((a, a, b), (a, b, a), (b, a, a)):
        w = closest_point_weights(np.array([0.4, 0.7, 0.0]), *x)
        assert all(math.isfinite(v) for v in w)
        assert np.asarray(w) @ np.stack(x) == pytest.approx([0.4, 0.0, 0.0])


def test_contact_begins_only_below_the_surface() -> None:
    p = grid_patch()
    loop = PatchLoop(p, LoopConfig())
    above = loop.tick(centre(p) + 0.001 * UP, UP)
    assert not above.in_contact and not above.events
    below = loop.tick(centre(p) - 0.0001 * UP, UP)
    assert below.in_contact and below.events == [(LoopEvent.CONTACT_BEGIN, p.contact_face)]


def test_cutting_threshold_starts_and_stops_a_cut() -> None:
    p = grid_patch(cut_threshold=0.3)
    p.cut_keep = 0.5
    loop = PatchLoop(p, LoopConfig(tool_cuts=True))
    events = []
    normals, forces = [], []
    for k in range(600):
        depth = min(k, 300) * 3e-5
        out = loop.tick(centre(p) - depth * UP, UP)
        events += [e for e, _ in out.events]
        normals.append(out.normal_force)
        forces.append(out.force[2])
    assert LoopEvent.CUT_START in events and loop.cutting
    k = int(np.argmax(np.array(normals) > 0.3))
    assert forces[k] == pytest.approx(0.5 * normals[k])  # [0112] feedback reduced once cutting
    out = loop.tick(centre(p) + 0.01 * UP, UP)
    assert LoopEvent.CUT_STOP in [e for e, _ in out.events]


@pytest.mark.parametrize("release,stops", [(1.0, True), (0.8, False)])
def test_cut_stops_below_the_threshold_unless_a_hysteresis_is_asked(release: float, stops: bool) -> None:
    # [0117]: cutting is discontinued when the force falls below the cutting force threshold; a hysteresis
    # (release < 1) is the option that keeps it going down to release x threshold.
    p = grid_patch(cut_threshold=0.3)
    p.cut_release = release
    loop = PatchLoop(p, LoopConfig(tool_cuts=True))
    depth = 0.0
    out = loop.tick(centre(p), UP)
    while out.normal_force <= 0.3:  # press until the cut starts
        depth += 2e-5
        out = press(loop, centre(p) - depth * UP, 20)
    assert loop.cutting
    while out.normal_force > 0.9 * 0.3:  # ease off to just below the threshold, never below 0.8 of it
        depth -= 2e-6
        out = press(loop, centre(p) - depth * UP, 20)
    assert out.normal_force > 0.8 * 0.3
    assert loop.cutting != stops


def test_blunt_tool_never_cuts() -> None:
    p = grid_patch(cut_threshold=0.01)
    loop = PatchLoop(p, LoopConfig(tool_cuts=False))
    out = press(loop, centre(p) - 0.005 * UP, 100)
    assert not loop.cutting and out.normal_force > 0.01


def test_ring_update_moves_the_far_ends_and_changes_the_force() -> None:
    p = fan_patch()
    loop = PatchLoop(p, LoopConfig())
    tool = np.array([0.0, 0.0, -0.003])
    f0 = press(loop, tool, 10).normal_force
    loop.set_ring(np.arange(1, 7), p.homes[1:] - 0.003 * UP)  # the host says the ring sank with the tool
    f1 = press(loop, tool, 10).normal_force
    assert f1 < f0
    with pytest.raises(ValueError, match="not a ring node"):
        loop.set_ring(np.array([0]), np.zeros((1, 3)))


@pytest.mark.parametrize("field,mutate,index", [
    ("masses", lambda p: p.masses.__setitem__(3, 0.0), 3),
    ("positions", lambda p: p.positions.__setitem__((4, 1), np.nan), 4),
    ("springs", lambda p: p.springs.__setitem__((5, 1), 999), 5),
    ("spring_ks", lambda p: p.spring_ks.__setitem__(2, -1.0), 2),
    ("faces", lambda p: p.faces.__setitem__((1, 2), p.faces[1, 0]), 1),
    ("contact_face", lambda p: setattr(p, "contact_face", 10_000), -1),
])
def test_bad_patch_names_field_index_and_value(field: str, mutate, index: int) -> None:  # type: ignore[no-untyped-def]
    p = grid_patch()
    mutate(p)
    with pytest.raises(PatchError) as e:
        PatchLoop(p)
    assert e.value.field == field and e.value.index == index
    assert field in str(e.value) and "expected" in str(e.value)


def test_non_finite_tool_state_is_rejected() -> None:
    loop = PatchLoop(grid_patch())
    with pytest.raises(ValueError, match="finite"):
        loop.tick(np.array([np.nan, 0.0, 0.0]), UP)
    with pytest.raises(ValueError, match="non-zero"):
        loop.tick(np.zeros(3), np.zeros(3))


def test_friction_opposes_sliding_and_vanishes_at_rest() -> None:
    p = grid_patch()
    p.friction = np.full(len(p.faces), 0.4)
    loop = PatchLoop(p, LoopConfig(technique=Technique.PUSH_FACE, combine=Combine.WEIGHTED))
    start = centre(p) - 0.002 * UP
    press(loop, start, 200)
    rest = loop.tick(start, UP)
    assert rest.force[0] == 0.0 and rest.force[1] == 0.0
    out = None
    for k in range(1, 40):  # 10 mm/s along +x, above the 2 mm/s stick threshold
        out = loop.tick(start + np.array([k * 1e-5, 0.0, 0.0]), UP)
    assert out is not None
    assert out.force[0] == pytest.approx(-0.4 * out.normal_force, rel=1e-9)
    assert out.force[1] == pytest.approx(0.0, abs=1e-12)
    slow = loop.tick(start + np.array([39e-5 + 1e-6, 0.0, 0.0]), UP)  # 1 mm/s: half the stick threshold
    assert slow.force[0] == pytest.approx(-0.4 * slow.normal_force * 0.5, rel=1e-6)
