"""A 3-DOF Cartesian haptic mechanism: three prismatic axes, each driven by a motor through a capstan.

Joint i has angle q_i (rad); the handle sits at x = origin + r q, so the Jacobian is J = diag(r) and a
Cartesian force F needs the joint torques tau = J^T F (the virtual-work identity tau . dq = F . dx).
Each joint carries the motor's torque limit (the command saturates per joint, as a real driver does,
which bends a saturated force towards the unsaturated axes), the reflected inertia of rotor and moving
stage, viscous and Coulomb friction with stiction, an encoder of finite resolution, and end stops.
The board only ever sees the quantised encoder angles.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

Vec = npt.NDArray[np.float64]


@dataclass
class MechanismParams:
    drum_radius_m: float = 0.01                   # capstan radius: x = r q
    rotor_inertia: float = 2.0e-6                 # kg m^2 per motor
    stage_mass_kg: Vec = field(default_factory=lambda: np.array([0.15, 0.10, 0.08]))
    torque_limit_nm: float = 0.08                 # per joint: 8 N at the handle with r = 1 cm
    viscous_nms: float = 2.0e-5                   # N m s / rad
    coulomb_nm: float = 1.0e-3                    # N m (0.1 N at the handle)
    encoder_counts_per_rev: int = 4 * 4096        # quadrature 4096-line encoder
    origin_m: Vec = field(default_factory=lambda: np.zeros(3))
    travel_m: float = 0.08                        # +/- travel about the origin, then end stops
    end_stop_stiffness: float = 2.0e4             # N/m


class CartesianMechanism:
    def __init__(self, params: MechanismParams | None = None, x0: npt.ArrayLike | None = None) -> None:
        self.p = params or MechanismParams()
        r = self.p.drum_radius_m
        self.q = np.zeros(3) if x0 is None else (np.asarray(x0, dtype=np.float64) - self.p.origin_m) / r
        self.qd = np.zeros(3)
        # Reflected inertia at each joint: rotor plus the stage it moves (m r^2).
        self.inertia = self.p.rotor_inertia + self.p.stage_mass_kg * r * r
        self.count_step = 2.0 * np.pi / self.p.encoder_counts_per_rev
        self.last_torque = np.zeros(3)
        self.saturated = False

    def jacobian(self) -> Vec:
        return np.diag(np.full(3, self.p.drum_radius_m))

    def position(self) -> Vec:
        return self.p.origin_m + self.p.drum_radius_m * self.q

    def velocity(self) -> Vec:
        return self.p.drum_radius_m * self.qd

    def encoder_counts(self) -> npt.NDArray[np.int64]:
        return np.floor(self.q / self.count_step + 0.5).astype(np.int64)

    def measured_position(self) -> Vec:
        """What the board computes from its encoders: the tool point, quantised."""
        return self.p.origin_m + self.p.drum_radius_m * self.encoder_counts() * self.count_step

    def torques_for(self, force: npt.ArrayLike) -> Vec:
        """tau = J^T F, then the per-joint torque limit."""
        tau = self.jacobian().T @ np.asarray(force, dtype=np.float64)
        lim = self.p.torque_limit_nm
        self.saturated = bool(np.any(np.abs(tau) > lim))
        return np.clip(tau, -lim, lim)

    def step(self, motor_force: npt.ArrayLike, hand_force: npt.ArrayLike, dt: float) -> None:
        """Advance by dt under the commanded Cartesian motor force and the force the hand applies.

        Per joint in plain floats: three-element numpy arithmetic costs more in call overhead than the
        physics, and this runs ten times per board tick."""
        p = self.p
        r = p.drum_radius_m
        lim, tc, b = p.torque_limit_nm, p.coulomb_nm, p.viscous_nms
        mf = [float(v) for v in motor_force]  # type: ignore[union-attr]
        hf = [float(v) for v in hand_force]  # type: ignore[union-attr]
        q, qd = self.q.tolist(), self.qd.tolist()
        sat = False
        for i in range(3):
            # tau = J^T F with J = diag(r), saturated per joint as a motor driver does.
            tau = r * mf[i]
            if tau > lim or tau < -lim:
                sat = True
                tau = lim if tau > 0 else -lim
            self.last_torque[i] = tau
            off = r * q[i]  # displacement from the origin along this axis
            excess = abs(off) - p.travel_m
            stop = (excess if off > 0 else -excess) if excess > 0 else 0.0
            drive = tau + r * (hf[i] - p.end_stop_stiffness * stop)
            w = qd[i]
            inertia = float(self.inertia[i])
            if abs(w) < 1e-9:
                # Stiction: a joint at rest stays at rest while the drive is below the Coulomb level.
                if abs(drive) <= tc:
                    qd[i] = 0.0
                    continue
                net = drive - (tc if drive > 0 else -tc)
            else:
                net = drive - (tc if w > 0 else -tc)
            # Viscous friction implicitly (stable for any dt): I (w' - w) = dt (net - b w').
            w_new = (inertia * w + dt * net) / (inertia + dt * b)
            if abs(w) >= 1e-9 and (w_new > 0) != (w > 0):
                w_new = 0.0  # Coulomb friction stops a joint but never reverses it within a step
            qd[i] = w_new
            q[i] += dt * w_new
        self.saturated = sat
        self.q = np.array(q)
        self.qd = np.array(qd)
