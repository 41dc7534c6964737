#include "hapticsim/physics/integrator.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::physics {

std::string_view to_string(Integrator integrator) {
  switch (integrator) {
    case Integrator::kPatentEq3: return "eq3";
    case Integrator::kSymplecticEuler: return "symplectic_euler";
    case Integrator::kVelocityVerlet: return "velocity_verlet";
    case Integrator::kImplicitEuler: return "implicit_euler";
  }
  return "unknown";
}

Integrator parse_integrator(std::string_view text, std::string_view where) {
  for (const Integrator i : kAllIntegrators) {
    if (text == to_string(i)) return i;
  }
  throw PhysicsError(std::string(where) + " = \"" + std::string(text) +
                     "\": expected one of eq3, symplectic_euler, velocity_verlet, implicit_euler");
}

namespace {

// One step of each integrator on the scalar oscillator, written exactly as the engine does it, with
// state (x, v, x_prev). Linear, so the amplification matrix is its action on the unit vectors.
Eigen::Vector3d step_1dof(Integrator integ, double w, double z, double h, const Eigen::Vector3d& s) {
  const double x = s[0], v = s[1], xp = s[2];
  const double k = w * w;      // per unit mass
  const double c = 2.0 * z * w;
  switch (integ) {
    case Integrator::kPatentEq3: {
      const double a = -k * x - c * (x - xp) / h;
      return {x + v * h + 0.5 * a * h * h, v + a * h, x};
    }
    case Integrator::kSymplecticEuler: {
      const double vn = v + h * (-k * x - c * v);
      return {x + h * vn, vn, x};
    }
    case Integrator::kVelocityVerlet: {
      const double vh = v + 0.5 * h * (-k * x - c * v);
      const double xn = x + h * vh;
      return {xn, vh + 0.5 * h * (-k * xn - c * vh), x};
    }
    case Integrator::kImplicitEuler: {
      // (1 + h c + h^2 k) dv = h (a(x, v) - h k v)
      const double dv = h * (-k * x - c * v - h * k * v) / (1.0 + h * c + h * h * k);
      const double vn = v + dv;
      return {x + h * vn, vn, x};
    }
  }
  return s;
}

}  // namespace

double amplification(Integrator integrator, double omega, double zeta, double dt) {
  Eigen::Matrix3d m;
  for (int c = 0; c < 3; ++c) m.col(c) = step_1dof(integrator, omega, zeta, dt, Eigen::Vector3d::Unit(c));
  // Only eq. (3) with damping reads x_prev; otherwise that column is zero and the spectrum is that of
  // the (x, v) block, whose eigenvalues have a closed form. (A general eigen solver loses half the
  // digits on the double root near dt -> 0 and would call a neutral step unstable.)
  if (m.col(2).cwiseAbs().maxCoeff() == 0.0) {
    const double tr = m(0, 0) + m(1, 1);
    const double det = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0);
    const double disc = 0.25 * tr * tr - det;
    if (disc < 0.0) return std::sqrt(det);
    const double r = std::sqrt(disc);
    return std::max(std::fabs(0.5 * tr + r), std::fabs(0.5 * tr - r));
  }
  const Eigen::Vector3cd ev = m.eigenvalues();
  return ev.cwiseAbs().maxCoeff();
}

double symplectic_dt_bound(double omega, double zeta) {
  if (!(omega > 0.0)) return std::numeric_limits<double>::infinity();
  return 2.0 / omega * (std::sqrt(1.0 + zeta * zeta) - zeta);
}

double stable_dt_bound(Integrator integrator, double omega, double zeta) {
  if (integrator == Integrator::kImplicitEuler || !(omega > 0.0)) return std::numeric_limits<double>::infinity();
  // Scan H = w dt on a log grid; the first unstable point past a stable one brackets the bound.
  constexpr double kTol = 1e-12;
  double lo = 0.0;
  bool any_stable = false;
  for (double hh = 1e-4; hh <= 1e3; hh *= 1.05) {
    const bool stable = amplification(integrator, omega, zeta, hh / omega) <= 1.0 + kTol;
    if (stable) {
      any_stable = true;
      lo = hh;
    } else if (any_stable) {
      double a = lo, b = hh;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (a + b);
        if (amplification(integrator, omega, zeta, mid / omega) <= 1.0 + kTol) a = mid; else b = mid;
      }
      return a / omega;
    }
  }
  return any_stable ? lo / omega : 0.0;
}

}  // namespace hapticsim::physics
