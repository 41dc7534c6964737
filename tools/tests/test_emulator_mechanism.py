"""Mechanism model, scripted hand, time base and the closed loop (no protocol)."""
from __future__ import annotations

import numpy as np
import pytest

from hapticsim.emulator.closed_loop import ClosedLoop, bare_board
from hapticsim.emulator.hand import HandImpedance, ScriptedHand, Trajectory, min_jerk
from hapticsim.emulator.mechanism import CartesianMechanism, MechanismParams
from hapticsim.emulator.patch import grid_patch
from hapticsim.emulator.patch_loop import LoopConfig, PatchLoop
from hapticsim.emulator.scenarios import SCENARIOS, make_scenario
from hapticsim.emulator.timebase import VirtualClock


def test_joint_torques_are_jacobian_transpose_times_force_with_limits() -> None:
    m = CartesianMechanism(MechanismParams(drum_radius_m=0.02, torque_limit_nm=0.1))
    tau = m.torques_for([1.0, -2.0, 3.0])
    assert tau == pytest.approx(m.jacobian().T @ np.array([1.0, -2.0, 3.0]))
    assert not m.saturated
    tau = m.torques_for([10.0, 0.0, -10.0])  # 0.2 N m asked, 0.1 available
    assert m.saturated and tau == pytest.approx([0.1, 0.0, -0.1])


def test_encoder_quantises_position() -> None:
    p = MechanismParams(encoder_counts_per_rev=1000, drum_radius_m=0.01)
    m = CartesianMechanism(p, x0=[0.00123456, 0.0, 0.0])
    step = 2 * np.pi * 0.01 / 1000
    meas = m.measured_position()
    assert abs(meas[0] - m.position()[0]) <= step / 2 + 1e-15
    assert (meas[0] / step) == pytest.approx(round(meas[0] / step), abs=1e-9)


def test_stiction_holds_below_coulomb_and_force_accelerates_above() -> None:
    p = MechanismParams(coulomb_nm=1e-3, drum_radius_m=0.01)  # 0.1 N at the handle
    m = CartesianMechanism(p)
    for _ in range(100):
        m.step([0.05, 0.0, 0.0], np.zeros(3), 1e-4)
    assert m.position()[0] == 0.0
    for _ in range(100):
        m.step([0.5, 0.0, 0.0], np.zeros(3), 1e-4)
    assert m.position()[0] > 0.0 and m.velocity()[0] > 0.0


def test_inertia_sets_the_acceleration() -> None:
    p = MechanismParams(coulomb_nm=0.0, viscous_nms=0.0)
    m = CartesianMechanism(p)
    dt, n, f = 1e-5, 100, 1.0
    for _ in range(n):
        m.step([f, 0, 0], np.zeros(3), dt)
    accel = f * p.drum_radius_m ** 2 / m.inertia[0]  # reflected mass: I / r^2
    assert m.velocity()[0] == pytest.approx(accel * dt * n, rel=1e-9)


def test_min_jerk_profile() -> None:
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == pytest.approx(0.5)
    assert min_jerk(-1.0) == 0.0 and min_jerk(2.0) == 1.0


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_scenario_starts_above_and_goes_below_the_surface(name: str) -> None:
    c = np.array([0.01, 0.02, 0.0])
    t = make_scenario(name, c)
    z = np.array([t.position(x)[2] for x in np.linspace(0.0, t.end_time, 400)])
    assert z[0] > 0.005 and z.min() < 0.0


def test_unknown_scenario_names_the_choices() -> None:
    with pytest.raises(ValueError, match="press-slide"):
        make_scenario("nope", np.zeros(3))


def test_tremor_and_jerk_modify_the_path() -> None:
    c = np.zeros(3)
    calm, shaky = make_scenario("hold", c), make_scenario("tremor", c)
    ts = np.linspace(0.8, 1.5, 200)
    assert np.ptp([shaky.position(x)[0] for x in ts]) > 1e-4 > np.ptp([calm.position(x)[0] for x in ts])
    j = make_scenario("jerk", c)
    t0 = j.jerks[0].t0
    assert np.linalg.norm(j.position(t0 + 0.006) - j.position(t0 - 0.001)) > 0.005


def run_press(ks: float, depth: float = 0.004, hand_k: float = 400.0) -> tuple[ClosedLoop, np.ndarray]:
    p = grid_patch(ks=ks, home_ks=ks / 4)
    c = p.homes[p.faces[p.contact_face]].mean(axis=0)
    traj = Trajectory.start_at(c + [0, 0, 0.002]).move(c - [0, 0, depth], 0.2, "press").hold(0.5)
    loop = PatchLoop(p, LoopConfig(iterations=2))
    cl = ClosedLoop(bare_board(loop), ScriptedHand(traj, HandImpedance(hand_k, 4.0)),
                    CartesianMechanism(MechanismParams(origin_m=traj.position(0.0)), x0=traj.position(0.0)),
                    substeps=4)
    cl.run(traj.end_time)
    return cl, c


def test_closed_loop_stiff_tissue_pushes_the_hand_back() -> None:
    soft, c = run_press(50.0)
    stiff, _ = run_press(2000.0)
    z_soft, z_stiff = soft.trace.position[-1][2], stiff.trace.position[-1][2]
    assert z_stiff > z_soft  # the hand sinks less into stiff tissue than the script asks
    target = c[2] - 0.004
    assert z_soft - target < 0.5 * (z_stiff - target)
    # At rest the hand holds the rendered force (minus friction, 0.1 N at the handle).
    f_dev, f_hand = stiff.trace.force[-1][2], stiff.trace.hand_force[-1][2]
    assert f_dev > 0.3
    assert f_hand + f_dev == pytest.approx(0.0, abs=0.11)


def test_virtual_clock_is_lock_step() -> None:
    vc = VirtualClock(1e-3)
    assert vc.wait_next() == pytest.approx(1e-3)
    assert vc.advance_to(0.0105) == 9
