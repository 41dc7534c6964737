#include "hapticsim/contact/spring_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hapticsim::contact {

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& field, std::size_t index, const std::string& value,
                       const std::string& expected) {
  std::ostringstream m;
  m << source << ": " << field << "[" << index << "] = " << value << ": expected " << expected;
  throw std::invalid_argument(m.str());
}

std::string str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void check_params(const std::string& source, const char* field, std::size_t i, const Params& p) {
  if (!(std::isfinite(p.ks) && p.ks >= 0)) fail(source, std::string(field) + ".ks", i, str(p.ks), "finite >= 0");
  if (!(std::isfinite(p.kd) && p.kd >= 0)) fail(source, std::string(field) + ".kd", i, str(p.kd), "finite >= 0");
  if (!(std::isfinite(p.rest) && p.rest >= 0)) fail(source, std::string(field) + ".rest", i, str(p.rest), "finite >= 0");
}

}  // namespace

void validate_spring_mesh(const SpringMesh& m, const std::string& source) {
  const std::size_t n = m.position.size();
  auto size_check = [&](const char* field, std::size_t got, std::size_t want) {
    if (got != want) fail(source, std::string(field) + ".size", 0, std::to_string(got), std::to_string(want) + " entries");
  };
  size_check("home", m.home.size(), n);
  size_check("mass", m.mass.size(), n);
  size_check("home_spring", m.home_spring.size(), n);
  size_check("edge_params", m.edge_params.size(), m.edges.size());
  if (!m.edge_return.empty()) size_check("edge_return", m.edge_return.size(), m.edges.size());
  if (!m.face_friction.empty()) size_check("face_friction", m.face_friction.size(), m.triangles.size());
  if (!m.pinned.empty()) size_check("pinned", m.pinned.size(), n);
  for (std::size_t i = 0; i < m.pinned.size(); ++i) {
    if (m.pinned[i] > 1) fail(source, "pinned", i, std::to_string(m.pinned[i]), "0 or 1");
  }
  validate_surface(m.current(), source);
  for (std::size_t i = 0; i < n; ++i) {
    if (!core::is_finite(m.home[i])) fail(source, "home", i, "non-finite", "finite coordinates");
    if (!(std::isfinite(m.mass[i]) && m.mass[i] > 0)) fail(source, "mass", i, str(m.mass[i]), "finite > 0 (kg)");
    check_params(source, "home_spring", i, m.home_spring[i]);
  }
  for (std::size_t e = 0; e < m.edges.size(); ++e) {
    for (int k = 0; k < 2; ++k) {
      const std::int32_t v = m.edges[e][static_cast<std::size_t>(k)];
      if (v < 0 || static_cast<std::size_t>(v) >= n) {
        fail(source, "edges", e, std::to_string(v), "a node index in [0, " + std::to_string(n) + ")");
      }
    }
    if (m.edges[e][0] == m.edges[e][1]) fail(source, "edges", e, std::to_string(m.edges[e][0]), "two distinct nodes");
    check_params(source, "edge_params", e, m.edge_params[e]);
    if (!m.edge_return.empty()) check_params(source, "edge_return", e, m.edge_return[e]);
  }
  for (std::size_t f = 0; f < m.face_friction.size(); ++f) {
    if (!(std::isfinite(m.face_friction[f]) && m.face_friction[f] >= 0)) {
      fail(source, "face_friction", f, str(m.face_friction[f]), "finite >= 0");
    }
  }
}

SpringMesh make_spring_mesh(const std::vector<Vec3>& positions, const std::vector<Triangle>& triangles, double ks,
                            double kd, double home_ks, double mass, double friction) {
  SpringMesh m;
  m.position = positions;
  m.home = positions;
  m.mass.assign(positions.size(), mass);
  m.home_spring.assign(positions.size(), Params{home_ks, 0, 0});
  m.triangles = triangles;
  if (friction > 0) m.face_friction.assign(triangles.size(), friction);
  std::vector<std::array<std::int32_t, 2>> e;
  e.reserve(triangles.size() * 3);
  for (const Triangle& t : triangles)
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
      e.push_back({std::min(a, b), std::max(a, b)});
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  m.edges = e;
  m.edge_params.reserve(e.size());
  for (const auto& ed : e) {
    const double rest = core::norm(positions[static_cast<std::size_t>(ed[1])] - positions[static_cast<std::size_t>(ed[0])]);
    m.edge_params.push_back({ks, kd, rest});
  }
  return m;
}

SpringMesh make_grid_mesh(int nx, int ny, double h, double z, double ks, double home_ks, double mass) {
  std::vector<Vec3> p;
  std::vector<Triangle> t;
  p.reserve(static_cast<std::size_t>((nx + 1) * (ny + 1)));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) p.push_back({i * h, j * h, z});
  auto id = [nx](int i, int j) { return static_cast<std::int32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      t.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      t.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return make_spring_mesh(p, t, ks, 0, home_ks, mass);
}

}  // namespace hapticsim::contact
