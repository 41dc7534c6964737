#include "sparse_stiffness.hpp"

#include <cmath>
#include <limits>

namespace hapticsim::physics::detail {

Block spring_block(const Vec3d& xi, const Vec3d& xt, const core::SpringParams<double>& p, ForceLaw law, double power,
                   bool clamp_geometric) {
  Block b;
  const Vec3d d = xt - xi;
  const double len = core::norm(d);
  if (!(len > std::numeric_limits<double>::min())) {
    // No direction. For a zero-rest Hooke spring (a home spring at rest) the force k_s (x_t - x_i) is
    // linear, so its Jacobian is k_s I; otherwise the force is zero here and so is its linearisation.
    const double kk = (law == ForceLaw::kHooke && p.rest == 0.0) ? p.ks : 0.0;
    b.k = kk * Eigen::Matrix3d::Identity();
    b.c.setZero();
    return b;
  }
  const Eigen::Vector3d u(d.x / len, d.y / len, d.z / len);
  const Eigen::Matrix3d uu = u * u.transpose();
  const double e = len - p.rest;
  double f = p.ks * e;        // elastic scalar
  double df = p.ks;           // its derivative in L
  if (law == ForceLaw::kPower) {
    const double ae = std::fabs(e);
    f = p.ks * e * std::pow(ae, power - 1.0);
    df = p.ks * power * std::pow(ae, power - 1.0);
  }
  double geometric = f / len;
  if (clamp_geometric && geometric < 0.0) geometric = 0.0;
  b.k = df * uu + geometric * (Eigen::Matrix3d::Identity() - uu);
  b.c = p.kd * uu;
  return b;
}

void assemble(const SpringSystem& s, std::span<const std::uint32_t> free_nodes, std::span<const std::int32_t> local,
              double a_m, double a_c, double a_k, bool clamp_geometric, std::vector<Eigen::Triplet<double>>& out,
              Eigen::VectorXd* kv) {
  auto add_block = [&](std::int32_t r, std::int32_t c, const Eigen::Matrix3d& m) {
    for (int a = 0; a < 3; ++a) {
      for (int bb = 0; bb < 3; ++bb) {
        if (m(a, bb) != 0.0) out.emplace_back(3 * r + a, 3 * c + bb, m(a, bb));
      }
    }
  };
  auto vec = [](const Vec3d& v) { return Eigen::Vector3d(v.x, v.y, v.z); };
  for (const std::uint32_t n : free_nodes) {
    const std::int32_t r = local[n];
    const Block hb = spring_block(s.position[n], s.home[n], s.home_params(n), s.law, s.power, clamp_geometric);
    Eigen::Matrix3d diag = a_m * s.mass[n] * Eigen::Matrix3d::Identity() + a_k * hb.k + a_c * hb.c;
    Eigen::Vector3d kvn = hb.k * vec(s.velocity[n]);
    for (std::uint32_t k = s.adj_begin[n]; k < s.adj_end[n]; ++k) {
      const std::uint32_t j = s.adj_node[k];
      const Block b = spring_block(s.position[n], s.position[j], s.spring_params(s.adj_spring[k]), s.law, s.power,
                                   clamp_geometric);
      // -dF_n/dx_n = +B, -dF_n/dx_j = -B (F_n depends on x_j - x_n).
      diag += a_k * b.k + a_c * b.c;
      kvn += b.k * vec(s.velocity[n]);
      const std::int32_t cj = local[j];
      if (cj >= 0) {
        add_block(r, cj, -(a_k * b.k + a_c * b.c));
        kvn -= b.k * vec(s.velocity[j]);
      }
    }
    add_block(r, r, diag);
    if (kv != nullptr) kv->segment<3>(3 * r) += kvn;
  }
}

}  // namespace hapticsim::physics::detail
