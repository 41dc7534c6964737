#include "hapticsim/mesh/physical.hpp"

#include <algorithm>
#include <cmath>

#include "core/spring_force.hpp"
#include "hapticsim/mesh/scene.hpp"

namespace hapticsim::mesh {

bool has_physical_form(const Material& mat) {
  return mat.areal_density > 0 || mat.youngs_modulus > 0 || mat.home_stiffness > 0 || mat.damping_ratio >= 0;
}

namespace {

double face_area(const Vec3d& a, const Vec3d& b, const Vec3d& c) { return 0.5 * norm(cross(b - a, c - a)); }

double membrane_factor(const Material& mat) {
  const double k = mat.youngs_modulus * mat.thickness * 4.0 / (3.0 * (1.0 + mat.poisson_ratio));
  return mat.half_edge_springs ? 0.5 * k : k;  // [0067]: each half-edge spring at ks/2, as build_mesh does
}

// Per-node constants and per-edge ks / kd of the physical form, over nodes, faces and edges given as
// (a, b, sum of adjacent face areas). Writes the means into `mat`.
void fill(std::span<const Vec3d> nodes, std::span<const Triangle> faces, const std::vector<std::array<double, 3>>& edges,
          const std::vector<std::array<std::size_t, 2>>& ends, Material& mat, std::vector<double>* mass,
          std::vector<double>* home_ks, std::vector<double>* home_kd, std::vector<double>* ks, std::vector<double>* kd) {
  const std::size_t n = nodes.size();
  std::vector<double> area(n, 0.0);
  for (const Triangle& t : faces) {
    const double a = face_area(nodes[t[0]], nodes[t[1]], nodes[t[2]]) / 3.0;
    for (const Index v : t) area[v] += a;
  }
  std::vector<double> m(n), hk(n), hd(n);
  double sm = 0, shk = 0, shd = 0, sks = 0, skd = 0;
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = mat.areal_density > 0 ? mat.areal_density * area[i] : (mass != nullptr ? (*mass)[i] : mat.node_mass);
    hk[i] = mat.home_stiffness > 0 ? mat.home_stiffness * area[i] : (home_ks != nullptr ? (*home_ks)[i] : mat.home_ks);
    hd[i] = mat.damping_ratio >= 0 ? 2.0 * mat.damping_ratio * std::sqrt(hk[i] * m[i])
                                   : (home_kd != nullptr ? (*home_kd)[i] : mat.home_kd);
    sm += m[i];
    shk += hk[i];
    shd += hd[i];
  }
  std::vector<double> k(ends.size()), d(ends.size());
  for (std::size_t e = 0; e < ends.size(); ++e) {
    const double len2 = edges[e][0];
    k[e] = mat.youngs_modulus > 0 ? membrane_factor(mat) * edges[e][1] / len2 : (ks != nullptr ? (*ks)[e] : mat.ks);
    const double ma = m[ends[e][0]], mb = m[ends[e][1]];
    d[e] = mat.damping_ratio >= 0 ? 2.0 * mat.damping_ratio * std::sqrt(k[e] * ma * mb / (ma + mb)) : (kd != nullptr ? (*kd)[e] : mat.kd);
    sks += k[e];
    skd += d[e];
  }
  const double nn = std::max<double>(1.0, static_cast<double>(n)), ne = std::max<double>(1.0, static_cast<double>(ends.size()));
  if (mat.areal_density > 0) mat.node_mass = sm / nn;
  if (mat.home_stiffness > 0) mat.home_ks = shk / nn;
  if (mat.youngs_modulus > 0) mat.ks = (mat.half_edge_springs ? 2.0 : 1.0) * sks / ne;  // build_mesh halves it again
  if (mat.damping_ratio >= 0) {
    mat.home_kd = shd / nn;
    mat.kd = skd / ne;
  }
  if (mass != nullptr) *mass = std::move(m);
  if (home_ks != nullptr) *home_ks = std::move(hk);
  if (home_kd != nullptr) *home_kd = std::move(hd);
  if (ks != nullptr) *ks = std::move(k);
  if (kd != nullptr) *kd = std::move(d);
}

}  // namespace

void apply_physical_material(Mesh& m, Material& mat) {
  if (!has_physical_form(mat)) return;
  std::vector<Triangle> faces(m.face_count());
  for (Index f = 0; f < m.face_count(); ++f) faces[f] = {m.face_nodes[f][0], m.face_nodes[f][1], m.face_nodes[f][2]};
  std::vector<std::array<double, 3>> edges(m.edge_count(), {0.0, 0.0, 0.0});
  std::vector<std::array<std::size_t, 2>> ends(m.edge_count());
  for (Index e = 0; e < m.edge_count(); ++e) {
    const Index a = m.hs_origin[2 * e], b = m.hs_origin[2 * e + 1];
    ends[e] = {a, b};
    edges[e][0] = norm_squared(m.home[a] - m.home[b]);
    for (const Index h : {2 * e, 2 * e + 1}) {
      const Index f = m.hs_face[h];
      if (f != kNone) edges[e][1] += face_area(m.home[faces[f][0]], m.home[faces[f][1]], m.home[faces[f][2]]);
    }
  }
  fill(m.home, faces, edges, ends, mat, &m.mass, &m.home_ks, &m.home_kd, &m.ks, &m.kd);
}

void physical_means(const Surface& s, Material& mat) {
  if (!has_physical_form(mat)) return;
  std::vector<std::array<std::size_t, 2>> ends;
  std::vector<std::array<double, 3>> edges;
  std::vector<std::pair<std::uint64_t, std::size_t>> keys;
  for (const Triangle& t : s.faces) {
    for (int c = 0; c < 3; ++c) {
      const std::size_t u = std::min(t[c], t[(c + 1) % 3]), v = std::max(t[c], t[(c + 1) % 3]);
      keys.emplace_back((static_cast<std::uint64_t>(u) << 32) | v, 0);
    }
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  for (const auto& [key, unused] : keys) {
    const auto a = static_cast<std::size_t>(key >> 32), b = static_cast<std::size_t>(key & 0xffffffffu);
    ends.push_back({a, b});
    const bool ok = a < s.nodes.size() && b < s.nodes.size();
    edges.push_back({ok ? norm_squared(s.nodes[a] - s.nodes[b]) : 1.0, 0.0, 0.0});
  }
  for (const Triangle& t : s.faces) {
    if (t[0] >= s.nodes.size() || t[1] >= s.nodes.size() || t[2] >= s.nodes.size()) return;  // build_mesh reports it
    const double a = face_area(s.nodes[t[0]], s.nodes[t[1]], s.nodes[t[2]]);
    for (int c = 0; c < 3; ++c) {
      const std::size_t u = std::min(t[c], t[(c + 1) % 3]), v = std::max(t[c], t[(c + 1) % 3]);
      const auto it = std::lower_bound(keys.begin(), keys.end(), std::make_pair((static_cast<std::uint64_t>(u) << 32) | v, std::size_t{0}));
      edges[static_cast<std::size_t>(it - keys.begin())][1] += a;
    }
  }
  fill(s.nodes, s.faces, edges, ends, mat, nullptr, nullptr, nullptr, nullptr, nullptr);
  // A degenerate surface may give zero means; build_mesh's validation then names the surface's own problem.
  if (!(mat.node_mass > 0)) mat.node_mass = 1.0;
  if (!(mat.ks > 0)) mat.ks = 1.0;
}

SettleReport settle_pretension(Scene& scene) {
  SettleReport r;
  std::vector<std::vector<Vec3d>> force(scene.objects.size());
  const double power = scene.objects.empty() || scene.objects[0].material.spring_power <= 0 ? 2.0 : scene.objects[0].material.spring_power;
  const core::ForceLaw law = scene.objects.empty() || scene.objects[0].material.spring_power <= 0 ? core::ForceLaw::kHooke : core::ForceLaw::kPower;
  auto pull = [&](const Vec3d& xi, const Vec3d& xj, double ks, double rest) {
    const core::SpringParams<double> p{ks, 0.0, rest};
    return core::spring_force(xi, xj, p, norm(xj - xi), 1.0, nullptr, law, power);
  };
  for (std::size_t o = 0; o < scene.objects.size(); ++o) {
    const Mesh& m = scene.objects[o].mesh;
    force[o].assign(m.node_count(), Vec3d{});
    for (Index e = 0; e < m.edge_count(); ++e) {
      const Index a = m.hs_origin[2 * e], b = m.hs_origin[2 * e + 1];
      const Vec3d f = pull(m.home[a], m.home[b], m.ks[e], m.rest_length[e]);
      force[o][a] += f;
      force[o][b] -= f;
    }
  }
  for (const ConnectorSpring& c : scene.connector_springs) {
    const Vec3d f = pull(scene.objects[c.object_a].mesh.home[c.node_a], scene.objects[c.object_b].mesh.home[c.node_b], c.ks, c.rest_length);
    force[c.object_a][c.node_a] += f;
    force[c.object_b][c.node_b] -= f;
  }
  for (std::size_t o = 0; o < scene.objects.size(); ++o) {
    Mesh& m = scene.objects[o].mesh;
    for (Index i = 0; i < m.node_count(); ++i) {
      const double f = norm(force[o][i]);
      r.max_force = std::max(r.max_force, f);
      if (f == 0) continue;
      if (!(m.home_ks[i] > 0)) {
        ++r.unsettled;
        continue;
      }
      // The home spring pulls towards its anchor with home_ks |home - x| (to the power p under the power law,
      // [0130]); at x = the user's geometry it balances the edges.
      const double stretch = law == core::ForceLaw::kPower ? std::pow(f / m.home_ks[i], 1.0 / power) : f / m.home_ks[i];
      const Vec3d shift = force[o][i] * (-stretch / f);
      m.home[i] += shift;
      r.max_shift = std::max(r.max_shift, norm(shift));
      ++r.nodes_moved;
    }
  }
  return r;
}

}  // namespace hapticsim::mesh
