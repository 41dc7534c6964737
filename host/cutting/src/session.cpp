#include "hapticsim/cutting/session.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <utility>
#include <stdexcept>
#include <string>

#include "hapticsim/cutting/error.hpp"

namespace hapticsim::cutting {
namespace {

constexpr std::size_t kNoIdx = static_cast<std::size_t>(-1);
using Bary = std::array<double, 3>;

bool contains(const std::vector<Index>& v, Index x) { return std::find(v.begin(), v.end(), x) != v.end(); }

// Barycentric coordinates of x projected onto the plane of (p0, p1, p2). False for a degenerate face.
bool barycentric(const Vec3d& p0, const Vec3d& p1, const Vec3d& p2, const Vec3d& x, Bary& out) {
  const Vec3d e1 = p1 - p0, e2 = p2 - p0, d = x - p0;
  const double a = dot(e1, e1), b = dot(e1, e2), c = dot(e2, e2);
  const double det = a * c - b * b;
  if (!(det > 1e-18 * a * c) || !std::isfinite(det)) return false;
  const double r1 = dot(d, e1), r2 = dot(d, e2);
  const double l1 = (c * r1 - b * r2) / det, l2 = (a * r2 - b * r1) / det;
  out = {1.0 - l1 - l2, l1, l2};
  return std::isfinite(out[0]) && std::isfinite(out[1]) && std::isfinite(out[2]);
}

Vec3d interpolate(const std::vector<Vec3d>& x, const std::array<Index, 3>& c, const Bary& b) {
  return x[c[0]] * b[0] + x[c[1]] * b[1] + x[c[2]] * b[2];
}

// The smallest corner sine of triangle (p0, p1, p2); 0 for a degenerate one.
double min_corner_sine(const Vec3d& p0, const Vec3d& p1, const Vec3d& p2) {
  const Vec3d q[3] = {p0, p1, p2};
  double worst = 1;
  for (int c = 0; c < 3; ++c) {
    const Vec3d e1 = q[(c + 1) % 3] - q[c], e2 = q[(c + 2) % 3] - q[c];
    const double l = norm(e1) * norm(e2);
    worst = std::fmin(worst, l > 0 ? norm(cross(e1, e2)) / l : 0.0);
  }
  return worst;
}

// The fan of polygon `poly` (points in order) from apex a: its triangles (a, k, k+1).
double fan_quality(std::span<const Vec3d> poly, std::size_t apex) {
  const std::size_t n = poly.size();
  double worst = 1;
  for (std::size_t k = 1; k + 1 < n; ++k)
    worst = std::fmin(worst, min_corner_sine(poly[apex], poly[(apex + k) % n], poly[(apex + k + 1) % n]));
  return worst;
}

// The apex whose fan has the largest smallest corner sine (the first one on a tie), and that sine.
std::pair<std::size_t, double> best_apex(std::span<const Vec3d> poly) {
  std::size_t apex = 0;
  double best = -1;
  for (std::size_t a = 0; a < poly.size(); ++a) {
    const double worst = fan_quality(poly, a);
    if (worst > best * (1 + 1e-9) + 1e-12) {
      best = worst;
      apex = a;
    }
  }
  return {apex, poly.size() < 3 ? 1.0 : best};
}

// A new node at barycentric b0 that would leave a face around it with a corner sine under `want` (the tool near a
// corner or an edge of its face) moves toward the face's centroid by the least step (tenths of the way) that does
// not, or to the best point on that way: the cut bends a little there instead of leaving a sliver. `quality(b)` is
// the smallest corner sine of the faces around the node at b. The tip and the start node share it.
template <class Quality>
std::array<double, 3> toward_centroid(const std::array<double, 3>& b0, double want, Quality&& quality) {
  std::array<double, 3> best = b0;
  double best_q = quality(b0);
  for (int k = 1; k <= 10 && best_q < want; ++k) {
    const double l = 0.1 * k;
    std::array<double, 3> b{};
    for (std::size_t i = 0; i < 3; ++i) b[i] = (1 - l) * b0[i] + l / 3.0;
    const double q = quality(b);
    if (q > best_q) {
      best_q = q;
      best = b;
    }
  }
  return best;
}

// Projection onto the triangle's closed region, then every coordinate raised to at least `margin`.
Bary clamp_inside(Bary b, double margin) {
  double s = 0;
  for (double& x : b) {
    x = std::fmax(x, margin);
    s += x;
  }
  for (double& x : b) x /= s;
  return b;
}

// How well direction d fits the corner sector of a face at x (edges to y and z): min of the two
// coordinates of d in the (unit) edge directions, normalised; >= 0 inside the sector.
double sector_score(const Vec3d& x, const Vec3d& y, const Vec3d& z, const Vec3d& d) {
  const Vec3d e1 = y - x, e2 = z - x;
  const double a = dot(e1, e1), b = dot(e1, e2), c = dot(e2, e2);
  const double det = a * c - b * b;
  if (!(det > 0)) return -2.0;
  const double r1 = dot(d, e1), r2 = dot(d, e2);
  const double al = (c * r1 - b * r2) / det * std::sqrt(a), be = (a * r2 - b * r1) / det * std::sqrt(c);
  const double den = std::fabs(al) + std::fabs(be);
  if (!(den > 0)) return -2.0;
  return std::fmin(al, be) / den;
}

std::array<Index, 3> rotate_to(const std::array<Index, 3>& f, Index first) {
  for (std::size_t k = 0; k < 3; ++k)
    if (f[k] == first) return {f[k], f[(k + 1) % 3], f[(k + 2) % 3]};
  throw std::logic_error("cutting: node " + std::to_string(first) + " is not a corner of the face");
}

void check_field(bool ok, const char* field, double value, const char* expected) {
  if (!ok)
    throw CutError(cut_message(std::string("cut.") + field, kNoIdx, std::to_string(value), expected));
}

}  // namespace

void validate(const CutConfig& c) {
  check_field(std::isfinite(c.snap) && c.snap >= 0 && c.snap < 0.5, "snap", c.snap, "0 <= snap < 0.5");
  check_field(std::isfinite(c.tip_margin) && c.tip_margin > 0 && c.tip_margin < 1.0 / 3.0, "tip_margin",
              c.tip_margin, "0 < margin < 1/3");
  check_field(std::isfinite(c.min_angle_deg) && c.min_angle_deg >= 0 && c.min_angle_deg < 30, "min_angle_deg",
              c.min_angle_deg, "0 <= min_angle_deg < 30");
  check_field(std::isfinite(c.boundary_start) && c.boundary_start >= 0 && c.boundary_start < 0.5, "boundary_start",
              c.boundary_start, "0 <= boundary_start < 0.5");
  check_field(c.max_transitions_per_advance > 0, "max_transitions_per_advance", c.max_transitions_per_advance, ">= 1");
  check_field(std::isfinite(c.node_mass_scale) && c.node_mass_scale > 0, "node_mass_scale", c.node_mass_scale, "> 0");
}

const char* to_string(Figure f) {
  switch (f) {
    case Figure::kNoFigure: return "none";
    case Figure::k18A: return "18A";
    case Figure::k18B: return "18B";
    case Figure::k18C: return "18C";
    case Figure::k18D: return "18D";
    case Figure::k19A: return "19A";
    case Figure::k19B: return "19B";
    case Figure::k19C: return "19C";
    case Figure::k19D: return "19D";
    case Figure::k19E: return "19E";
    case Figure::k19F: return "19F";
    case Figure::k19G: return "19G";
    case Figure::k19H: return "19H";
  }
  return "?";
}

CutSession::CutSession(Mesh& m, const CutConfig& cfg) : m_(m), cfg_(cfg) { validate(cfg); }

std::array<Index, 3> CutSession::frame() const {
  if (phase_ == Phase::kStartFace) return {ring_[0], ring_[1], ring_[2]};
  if (entry_ == Entry::kEdge) return {ring_[4], ring_[2], ring_[3]};  // ring D,E,v,w,u,F
  return {ring_[1], ring_[2], ring_[3]};                              // ring D,u,v,w,u'
}

EdgeMaterial CutSession::face_material(Index f) const {
  // "New springs take the material of the face": mean constants of its three edges, and its
  // pre-tension k_r = rest length / home length ([0042]).
  EdgeMaterial mat{0, 0, 0};
  Index h = m_.face_spring[f];
  int kr_count = 0;
  for (int c = 0; c < 3; ++c) {
    const Index e = h >> 1;
    mat.ks += m_.ks[e] / 3;
    mat.kd += m_.kd[e] / 3;
    const double len = norm(m_.home[m_.hs_origin[h]] - m_.home[m_.hs_origin[h ^ 1u]]);
    if (len > 0) {
      mat.kr += m_.rest_length[e] / len;
      ++kr_count;
    }
    h = m_.hs_next[h];
  }
  mat.kr = kr_count > 0 ? mat.kr / kr_count : 1.0;
  return mat;
}

Index CutSession::make_node(const Vec3d& pos, const Vec3d& home, const std::array<Index, 3>& c) {
  const double mass = cfg_.node_mass_scale * (m_.mass[c[0]] + m_.mass[c[1]] + m_.mass[c[2]]) / 3;
  const double hks = (m_.home_ks[c[0]] + m_.home_ks[c[1]] + m_.home_ks[c[2]]) / 3;
  const double hkd = (m_.home_kd[c[0]] + m_.home_kd[c[1]] + m_.home_kd[c[2]]) / 3;
  Index v;
  if (!spare_nodes_.empty()) {
    v = spare_nodes_.back();
    spare_nodes_.pop_back();
  } else {
    v = static_cast<Index>(m_.node_count());
    m_.position.emplace_back();
    m_.home.emplace_back();
    m_.velocity.emplace_back();
    m_.mass.push_back(0);
    m_.home_ks.push_back(0);
    m_.home_kd.push_back(0);
    m_.node_spring.push_back(kNone);
  }
  put(v, pos, home);
  m_.mass[v] = mass;
  m_.home_ks[v] = hks;
  m_.home_kd[v] = hkd;
  return v;
}

void CutSession::put(Index v, const Vec3d& pos, const Vec3d& home) {
  m_.position[v] = pos;
  m_.home[v] = cfg_.home_on_surface ? home : pos;
  m_.velocity[v] = Vec3d{};
}

void CutSession::note_point(const Vec3d& p) {
  path_.push_back(p);
  if (have_point_) stats_.length += norm(p - last_point_);
  last_point_ = p;
  have_point_ = true;
}

double CutSession::tip_quality() const {
  double worst = 1;
  for (Index f : region_) {
    const auto& n = m_.face_nodes[f];
    worst = std::fmin(worst, min_corner_sine(geo(n[0]), geo(n[1]), geo(n[2])));
  }
  return worst;
}

void CutSession::place_tip(const Bary& bary) {
  if (phase_ != Phase::kCutting) return;
  const auto c = frame();
  Bary b = clamp_inside(bary, cfg_.tip_margin);
  const Index d = ring_[0];
  // The tip is re-created where the tool is ([0119]: D at the current tool location). Where that would make a
  // face around it thinner than min_angle (the tool near a corner or an edge of the face), it moves toward the
  // face's centroid by the least step that does not: the cut bends a little there instead of leaving a sliver.
  b = toward_centroid(b, want_sine(), [&](const Bary& x) {
    put(d, interpolate(m_.position, c, x), interpolate(m_.home, c, x));
    return tip_quality();
  });
  put(d, interpolate(m_.position, c, b), interpolate(m_.home, c, b));
  refresh_rest_lengths(m_, d, mat_.kr);
  if (!contains(displaced_, d)) displaced_.push_back(d);
}

void CutSession::read_ring(Index tip, std::span<const Index> faces, std::size_t expect) {
  region_.assign(faces.begin(), faces.end());
  bnd_.clear();
  for (Index f : region_) {
    Index h = m_.face_spring[f];
    for (int c = 0; c < 3; ++c) {
      const Index t = m_.hs_face[h ^ 1u];
      if (t == kNone || !contains(region_, t)) bnd_.push_back(h);
      h = m_.hs_next[h];
    }
  }
  ring_.clear();
  Index cur = tip;
  for (std::size_t k = 0; k <= bnd_.size(); ++k) {
    Index next = kNone;
    for (Index b : bnd_)
      if (m_.hs_origin[b] == cur) next = m_.hs_origin[b ^ 1u];
    if (next == kNone) break;
    ring_.push_back(cur);
    cur = next;
    if (cur == tip) break;
  }
  if (cur != tip || ring_.size() != expect)
    throw std::logic_error("cutting: the face around tip " + std::to_string(tip) + " has a boundary of " +
                           std::to_string(ring_.size()) + " nodes, expected " + std::to_string(expect));
}

bool CutSession::choose_face_at_node(int ring_index, const Vec3d& dir, Index& face, int& chosen) const {
  int cands[2] = {ring_index, -1};
  if (phase_ == Phase::kCutting) {
    const int last = static_cast<int>(ring_.size()) - 1;
    if (ring_index == 1 || ring_index == last) cands[1] = ring_index == 1 ? last : 1;  // both copies
  }
  double best = -1e300;
  face = kNone;
  bool boundary = false;
  for (int j : cands) {
    if (j < 0) continue;
    const Index x = ring_[static_cast<std::size_t>(j)];
    boundary = boundary || mesh::is_boundary_node(m_, x);
    mesh::for_each_outgoing(m_, x, [&](Index h) {
      const Index f = m_.hs_face[h];
      if (f == kNone || contains(region_, f)) return;
      const auto c = rotate_to(m_.face_nodes[f], x);
      const double s = sector_score(geo(c[0]), geo(c[1]), geo(c[2]), dir);
      if (s > best) {
        best = s;
        face = f;
        chosen = j;
      }
    });
  }
  if (face == kNone) return false;
  // Pointing out of the mesh at a boundary node: the cut reaches the boundary there.
  if (boundary && best < -1e-6) return false;
  return true;
}

bool CutSession::step_exit(const Vec3d& x, Exit& ex) {
  const auto c = frame();
  const Vec3d p0 = geo(c[0]), p1 = geo(c[1]), p2 = geo(c[2]);
  Bary xb{};
  if (!barycentric(p0, p1, p2, x, xb)) return false;  // collapsed face: hold until it recovers
  const Bary& l = last_;
  int k = -1;
  double tmin = 2;
  for (int i = 0; i < 3; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    if (xb[ui] < 0) {
      const double li = std::fmax(l[ui], 0.0);
      const double t = li / (li - xb[ui]);
      if (t < tmin) {
        tmin = t;
        k = i;
      }
    }
  }
  if (k < 0) {
    if (phase_ == Phase::kCutting &&
        ((entry_ == Entry::kEdge && xb[2] > 1e-6) || (entry_ == Entry::kNode && xb[0] < 1 - 1e-6)))
      moved_in_ = true;
    last_ = xb;
    place_tip(xb);
    return false;
  }
  Bary eb{};
  double sum = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    eb[i] = std::fmax(0.0, l[i] + tmin * (xb[i] - l[i]));
    sum += eb[i];
  }
  eb[static_cast<std::size_t>(k)] = 0;
  sum = eb[0] + eb[1] + eb[2];
  if (!(sum > 0)) return false;
  for (double& v : eb) v /= sum;
  const int i0 = (k + 1) % 3, j0 = (k + 2) % 3;
  const double den = eb[static_cast<std::size_t>(i0)] + eb[static_cast<std::size_t>(j0)];
  const double s = den > 0 ? eb[static_cast<std::size_t>(j0)] / den : 0.5;
  bool node = false;
  int corner = -1;
  if (s < cfg_.snap) {
    node = true;
    corner = i0;
  } else if (s > 1 - cfg_.snap) {
    node = true;
    corner = j0;
  }
  const bool cutting = phase_ == Phase::kCutting;
  const bool at_entry_point =
      cutting && entry_ == Entry::kEdge && k == 2 && !node && std::fabs(s - t_entry_) < cfg_.snap;
  // Leaving at once through the element the tool came in by (it never moved into the face): clamp.
  if (cutting && !moved_in_ && tmin < 1e-9) {
    const bool through_entry = (entry_ == Entry::kEdge && k == 2) || (entry_ == Entry::kNode && node && corner == 0);
    if (through_entry) {
      Bary cb = clamp_inside(xb, 0.0);
      last_ = cb;
      place_tip(cb);
      return false;
    }
  }
  const Vec3d dir = p0 * (xb[0] - l[0]) + p1 * (xb[1] - l[1]) + p2 * (xb[2] - l[2]);
  ex = exit_at(k, node, corner, s, at_entry_point, interpolate(m_.position, c, eb), interpolate(m_.home, c, eb), dir);
  // Where leaving through the edge would leave a face of the cut thinner than min_angle (the tool crosses
  // the edge at a shallow angle, or close to a node or to the entry point), it leaves through the end of the edge
  // that leaves the fattest faces instead: the crossing snaps to that node, the cut follows the edge a little.
  const double want = want_sine();
  if (!ex.node && exit_quality(ex) < want) {
    double best_q = exit_quality(ex);
    for (const int cn : {i0, j0}) {
      if (cutting && entry_ == Entry::kNode && cn == 0 && !moved_in_) continue;  // not back through the entry node
      const Vec3d np = m_.position[c[static_cast<std::size_t>(cn)]], nh = m_.home[c[static_cast<std::size_t>(cn)]];
      const Exit alt = exit_at(k, true, cn, s, false, np, nh, dir);
      const double qa = exit_quality(alt);
      if (qa > best_q * (1 + 1e-9) + 1e-12) {
        best_q = qa;
        ex = alt;
      }
    }
  }
  return true;
}

CutSession::Exit CutSession::exit_at(int k, bool node, int corner, double s, bool at_entry_point, const Vec3d& pos,
                                     const Vec3d& home, const Vec3d& dir) const {
  Exit ex;
  ex.pos = pos;
  ex.home = home;
  ex.dir = dir;
  const bool cutting = phase_ == Phase::kCutting;
  if (!cutting) {
    ex.node = node;
    ex.ring_index = node ? corner : (k + 1) % 3;
    ex.s = s;
  } else if (entry_ == Entry::kEdge) {
    static constexpr int kCornerToRing[3] = {4, 2, 3};
    if (at_entry_point) {
      ex.node = true;
      ex.ring_index = s >= t_entry_ ? 1 : 5;
    } else if (node) {
      ex.node = true;
      ex.ring_index = kCornerToRing[corner];
    } else if (k == 2) {
      if (s > t_entry_) {
        ex.ring_index = 1;
        ex.s = (s - t_entry_) / (1 - t_entry_);
      } else {
        ex.ring_index = 4;
        ex.s = s / t_entry_;
      }
    } else {
      ex.ring_index = k == 0 ? 2 : 3;
      ex.s = s;
    }
  } else {
    static constexpr int kCornerToRing[3] = {1, 2, 3};
    if (node) {
      ex.node = true;
      ex.ring_index = kCornerToRing[corner];
    } else {
      ex.ring_index = k == 2 ? 1 : (k == 0 ? 2 : 3);
      ex.s = s;
    }
  }
  return ex;
}

double CutSession::want_sine() const { return std::sin(cfg_.min_angle_deg * 3.14159265358979323846 / 180.0); }

CutSession::Bary CutSession::start_point(const Exit& ex, int ri, double* quality) {
  const auto corners = frame();
  start_geo_.assign({geo(ring_[0]), geo(ring_[1]), geo(ring_[2])});
  if (!ex.node) start_geo_.insert(start_geo_.begin() + ri + 1, cfg_.home_on_surface ? ex.home : ex.pos);
  const auto fan_at = [&](const Bary& b) {
    const Vec3d p = interpolate(cfg_.home_on_surface ? m_.home : m_.position, corners, b);
    double worst = 1;
    for (std::size_t k = 0; k < start_geo_.size(); ++k)
      worst = std::fmin(worst, min_corner_sine(p, start_geo_[k], start_geo_[(k + 1) % start_geo_.size()]));
    return worst;
  };
  const Bary b = toward_centroid(start_bary_, want_sine(), fan_at);
  if (quality != nullptr) *quality = fan_at(b);
  return b;
}

double CutSession::exit_quality(const Exit& ex) {
  if (phase_ == Phase::kStartFace) {
    double q = 1;
    (void)start_point(ex, ex.ring_index, &q);
    return q;
  }
  // The left face's pieces as transition() cuts them (Figs. 19A-19H), each fanned from its best apex.
  const Vec3d qg = cfg_.home_on_surface ? ex.home : ex.pos;
  const std::size_t n = ring_.size() - 1, uri = static_cast<std::size_t>(ex.ring_index);
  const bool edge_entry = entry_ == Entry::kEdge;
  double worst = 1;
  auto piece = [&](std::initializer_list<Vec3d> head, std::size_t from, std::size_t to, bool q_last) {
    poly_geo_.assign(head);
    for (std::size_t i = from; i <= to && i <= n; ++i) poly_geo_.push_back(geo(ring_[i]));
    if (q_last) poly_geo_.push_back(qg);
    worst = std::fmin(worst, best_apex(poly_geo_).second);
  };
  if (!ex.node) {
    if (edge_entry && (uri == 1 || uri == n - 1)) {  // 19D
      piece({}, 0, uri, true);
      piece({geo(ring_[0]), qg}, uri + 1, n, false);
    } else {  // 19A, 19E, 19G
      piece({qg}, 1, uri, false);
      piece({qg}, uri + 1, n, false);
    }
  } else if (uri != 1 && uri != n) {  // 19B, 19C, 19F (19H and 19D through the entry point change nothing)
    piece({geo(ring_[uri])}, 1, uri - 1, false);
    piece({geo(ring_[uri])}, uri + 1, n, false);
  }
  return worst;
}

void CutSession::begin(Index face, const Vec3d& point) {
  if (active())
    throw CutError(cut_message("begin() on face", face, "a running cut", "end() of the previous cut first"));
  if (face >= m_.face_count())
    throw CutError(cut_message("begin() face", face, std::to_string(face), "a face below " + std::to_string(m_.face_count())));
  if (!core::is_finite(point)) throw CutError(cut_message("begin() point on face", face, "non-finite", "finite coordinates"));
  transitions_.clear();
  displaced_.clear();
  moved_faces_.clear();
  have_point_ = false;
  path_.clear();
  const auto c = m_.face_nodes[face];
  Bary b{};
  if (!barycentric(geo(c[0]), geo(c[1]), geo(c[2]), point, b))
    throw CutError(cut_message("begin() face", face, "zero area", "a face with area"));
  const Bary cb = clamp_inside(b, 0.0);
  // Close to an open boundary: the cut enters the face from outside (Fig. 18C/18D), so it can
  // separate a piece; elsewhere the face is the start-cut face of [0113].
  const auto fh = mesh::face_springs(m_, face);  // fh[i] runs c[i] -> c[i+1]
  int entry_edge = -1;
  for (int k = 0; k < 3; ++k) {
    const int i0 = (k + 1) % 3;
    if (cb[static_cast<std::size_t>(k)] < cfg_.boundary_start &&
        mesh::is_boundary_half(m_, fh[static_cast<std::size_t>(i0)] ^ 1u))
      entry_edge = k;
  }
  if (entry_edge < 0) {
    phase_ = Phase::kStartFace;
    region_.assign(1, face);
    ring_.assign(c.begin(), c.end());
    start_bary_ = clamp_inside(b, cfg_.tip_margin);
    last_ = cb;
    note_point(interpolate(cfg_.home_on_surface ? m_.home : m_.position, c, start_bary_));
    return;
  }
  // Enter from the boundary edge opposite corner `entry_edge`, at the projection of the point.
  const int k = entry_edge, i0 = (k + 1) % 3, j0 = (k + 2) % 3;
  const double den = cb[static_cast<std::size_t>(i0)] + cb[static_cast<std::size_t>(j0)];
  const double s = den > 0 ? cb[static_cast<std::size_t>(j0)] / den : 0.5;
  phase_ = Phase::kStartFace;  // transition() below reads the start face as ring
  region_.assign(1, face);
  ring_.assign(c.begin(), c.end());
  Exit ex;
  ex.pos = m_.position[c[static_cast<std::size_t>(i0)]] * (1 - s) + m_.position[c[static_cast<std::size_t>(j0)]] * s;
  ex.home = m_.home[c[static_cast<std::size_t>(i0)]] * (1 - s) + m_.home[c[static_cast<std::size_t>(j0)]] * s;
  if (s < cfg_.snap || s > 1 - cfg_.snap) {
    ex.node = true;
    ex.ring_index = s < cfg_.snap ? i0 : j0;
  } else {
    ex.ring_index = i0;
    ex.s = s;
  }
  enter_from_boundary(face, ex.ring_index, ex.node, ex.s, ex.pos, ex.home);
  // The tool point, re-expressed in the entered face (its corners are the same three nodes).
  const auto fc = frame();
  Bary nb{};
  last_ = ex.node ? Bary{1, 0, 0} : Bary{1 - t_entry_, t_entry_, 0};
  if (barycentric(geo(fc[0]), geo(fc[1]), geo(fc[2]), point, nb)) last_ = clamp_inside(nb, 0.0);
  place_tip(last_);
}

void CutSession::enter_from_boundary(Index face, int ring_index, bool node, double s, const Vec3d& pos,
                                     const Vec3d& home) {
  tris_.clear();
  mats_.clear();
  cuts_.clear();
  remove_.assign(1, face);
  const auto c = m_.face_nodes[face];
  const EdgeMaterial hm = face_material(face);
  const std::size_t n0 = m_.node_count(), f0 = m_.face_count();
  Index q;
  std::array<Index, 3> hc;
  double t = 0;
  if (node) {
    q = c[static_cast<std::size_t>(ring_index)];
    hc = rotate_to(c, q);
  } else {
    hc = rotate_to(c, c[static_cast<std::size_t>(ring_index)]);  // entry edge hc[0] -> hc[1]
    q = make_node(pos, home, c);
    t = s;
  }
  const Bary eb = node ? Bary{1, 0, 0} : Bary{1 - t, t, 0};
  const Bary tb = clamp_inside(eb, cfg_.tip_margin);
  const Index tip = make_node(interpolate(m_.position, hc, tb), interpolate(m_.home, hc, tb), c);
  if (node) {
    tris_.push_back({tip, hc[0], hc[1]});
    tris_.push_back({tip, hc[1], hc[2]});
    tris_.push_back({tip, hc[2], hc[0]});
    cuts_.emplace_back(hc[0], tip);
  } else {
    tris_.push_back({tip, q, hc[1]});
    tris_.push_back({tip, hc[1], hc[2]});
    tris_.push_back({tip, hc[2], hc[0]});
    tris_.push_back({tip, hc[0], q});
    cuts_.emplace_back(q, tip);
  }
  mats_.assign(1, hm);
  remesher_.apply(m_, remove_, tris_, cuts_, mats_, rr_);
  moved_faces_.insert(moved_faces_.end(), rr_.moved_faces.begin(), rr_.moved_faces.end());
  mat_ = hm;
  entry_ = node ? Entry::kNode : Entry::kEdge;
  t_entry_ = t;
  phase_ = Phase::kCutting;
  moved_in_ = false;
  read_ring(tip, rr_.faces, node ? 5 : 6);
  displaced_.push_back(tip);
  if (!node) displaced_.push_back(q);
  for (const auto& sp : rr_.split_nodes) displaced_.push_back(sp.second);
  stats_.nodes_created += m_.node_count() - n0;
  stats_.faces_created += m_.face_count() - f0;
  note_point(cfg_.home_on_surface ? home : pos);
  transitions_.push_back({Figure::kNoFigure, node ? Figure::k18D : Figure::k18C, node, pos, q});
}

void CutSession::transition(const Exit& ex) {
  const std::size_t n0 = m_.node_count(), f0 = m_.face_count();
  const bool start = phase_ == Phase::kStartFace;
  const std::size_t ring_n = ring_.size();
  int ri = ex.ring_index;
  // ---- the face entered ----
  Index h = kNone;
  std::array<Index, 3> hc{};
  double t = 0;
  if (!ex.node) {
    const Index x = ring_[static_cast<std::size_t>(ri)], y = ring_[(static_cast<std::size_t>(ri) + 1) % ring_n];
    Index half = kNone;
    for (Index f : region_) {
      Index g = m_.face_spring[f];
      for (int cc = 0; cc < 3; ++cc) {
        if (m_.hs_origin[g] == x && m_.hs_origin[g ^ 1u] == y) half = g;
        g = m_.hs_next[g];
      }
    }
    if (half == kNone) throw std::logic_error("cutting: exit edge not on the current face");
    h = m_.hs_face[half ^ 1u];
    if (h != kNone) hc = rotate_to(m_.face_nodes[h], y);  // entry edge y -> x = hc[0] -> hc[1]
    t = 1 - ex.s;
  } else {
    int chosen = ri;
    if (choose_face_at_node(ri, ex.dir, h, chosen)) {
      ri = chosen;
      hc = rotate_to(m_.face_nodes[h], ring_[static_cast<std::size_t>(ri)]);
    } else {
      h = kNone;
    }
  }
  const EdgeMaterial hm = h != kNone ? face_material(h) : mat_;
  tris_.clear();
  mats_.clear();
  cuts_.clear();
  remove_.clear();
  Index q = kNone, next_tip = kNone, moved_d = kNone;
  Figure left = Figure::kNoFigure;
  // Triangulates a piece of the face as a fan, from its first node as the figures do, unless another apex
  // gives fatter triangles (the first node on the same edge as two others, e.g. 19C where D' sits on B and AFD'
  // would be a line): the apex whose fan has the largest smallest corner angle, the first one on a tie.
  auto fan = [&](std::span<const Index> poly) {
    const std::size_t n = poly.size();
    if (n < 3) return;
    poly_geo_.clear();
    for (const Index v : poly) poly_geo_.push_back(geo(v));
    const std::size_t apex = best_apex(poly_geo_).first;
    for (std::size_t k = 1; k + 1 < n; ++k) {
      tris_.push_back({poly[apex], poly[(apex + k) % n], poly[(apex + k + 1) % n]});
      mats_.push_back(mat_);
    }
  };
  const auto corners = frame();
  if (start) {
    // Fig. 18A / 18B: the start-cut face becomes a fan around D at the start point ([0114]-[0116]). Where the
    // start point would make a thin fan face (near a corner or an edge), D moves toward the face's centroid by
    // the least step that keeps every fan face at min_angle, as a tip does.
    const Bary sb = start_point(ex, ri, nullptr);
    const Index d0 = make_node(interpolate(m_.position, corners, sb), interpolate(m_.home, corners, sb), corners);
    displaced_.push_back(d0);
    if (!path_.empty()) path_.front() = geo(d0);  // the cut starts where the start node went
    poly_.assign(ring_.begin(), ring_.end());
    if (!ex.node) {
      q = make_node(ex.pos, ex.home, corners);
      poly_.insert(poly_.begin() + ri + 1, q);
      left = Figure::k18A;
    } else {
      q = ring_[static_cast<std::size_t>(ri)];
      left = Figure::k18B;
    }
    remove_ = region_;
    for (std::size_t k = 0; k < poly_.size(); ++k) {
      tris_.push_back({d0, poly_[k], poly_[(k + 1) % poly_.size()]});
      mats_.push_back(mat_);
    }
    cuts_.emplace_back(d0, q);
  } else {
    // Figs. 19A-19H: the assumed end-cut face (ring D, r1..rn) becomes the intermediate-cut face.
    const Index d = ring_[0];
    const std::size_t n = ring_n - 1;
    const auto r = std::span<const Index>(ring_);
    remove_ = region_;
    const bool edge_entry = entry_ == Entry::kEdge;
    const auto uri = static_cast<std::size_t>(ri);
    if (!ex.node) {
      const bool keep = edge_entry && (uri == 1 || uri == n - 1);
      if (keep) {  // 19D: out through the ingress edge; D stays where the tool turned
        note_point(geo(d));
        q = make_node(ex.pos, ex.home, corners);
        poly_.assign(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(uri) + 1);
        poly_.push_back(q);
        fan(poly_);
        poly_.assign({d, q});
        poly_.insert(poly_.end(), r.begin() + static_cast<std::ptrdiff_t>(uri) + 1, r.end());
        fan(poly_);
        cuts_.emplace_back(d, q);
        left = Figure::k19D;
      } else {  // 19A, 19E, 19G: the tip becomes the exit point (D, D' its two sides)
        q = d;
        moved_d = d;
        put(d, ex.pos, ex.home);
        poly_.assign(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(uri) + 1);
        fan(poly_);
        poly_.assign(1, d);
        poly_.insert(poly_.end(), r.begin() + static_cast<std::ptrdiff_t>(uri) + 1, r.end());
        fan(poly_);
        left = edge_entry ? Figure::k19A : (uri == 2 ? Figure::k19E : Figure::k19G);
      }
    } else {
      q = ring_[uri];
      const bool keep = uri == 1 || uri == n;
      if (keep) {  // 19H (or 19D through the entry point itself): the face stays as assumed
        note_point(geo(d));
        remove_.clear();
        left = edge_entry ? Figure::k19D : Figure::k19H;
      } else {  // 19B, 19C, 19F: the tip merges into the exit node; D is free for the next face
        poly_.assign(1, q);
        poly_.insert(poly_.end(), r.begin() + 1, r.begin() + static_cast<std::ptrdiff_t>(uri));
        fan(poly_);
        poly_.assign(1, q);
        poly_.insert(poly_.end(), r.begin() + static_cast<std::ptrdiff_t>(uri) + 1, r.end());
        fan(poly_);
        next_tip = d;
        left = edge_entry ? (uri == 3 ? Figure::k19B : Figure::k19C) : Figure::k19F;
      }
    }
  }
  // ---- assume the face entered is the end-cut face (Fig. 18C / 18D) ----
  Index tip = kNone;
  Figure entered = Figure::kNoFigure;
  if (h != kNone) {
    const Bary eb = ex.node ? Bary{1, 0, 0} : Bary{1 - t, t, 0};
    const Bary tb = clamp_inside(eb, cfg_.tip_margin);
    const Vec3d tp = interpolate(m_.position, hc, tb), th = interpolate(m_.home, hc, tb);
    if (next_tip != kNone) {
      tip = next_tip;
      put(tip, tp, th);
    } else {
      tip = make_node(tp, th, hc);
    }
    if (ex.node) {
      tris_.push_back({tip, hc[0], hc[1]});
      tris_.push_back({tip, hc[1], hc[2]});
      tris_.push_back({tip, hc[2], hc[0]});
      cuts_.emplace_back(hc[0], tip);
      entered = Figure::k18D;
    } else {
      tris_.push_back({tip, q, hc[1]});
      tris_.push_back({tip, hc[1], hc[2]});
      tris_.push_back({tip, hc[2], hc[0]});
      tris_.push_back({tip, hc[0], q});
      cuts_.emplace_back(q, tip);
      entered = Figure::k18C;
    }
    for (int k = 0; k < (ex.node ? 3 : 4); ++k) mats_.push_back(hm);
    remove_.push_back(h);
  } else if (next_tip != kNone) {
    spare_nodes_.push_back(next_tip);  // tip merged into a boundary node: keep it for later cuts
  }
  if (!tris_.empty() || !remove_.empty()) {
    if (mats_.empty()) mats_.push_back(mat_);
    remesher_.apply(m_, remove_, tris_, cuts_, mats_, rr_);
    moved_faces_.insert(moved_faces_.end(), rr_.moved_faces.begin(), rr_.moved_faces.end());
  } else {
    rr_.clear();
  }
  if (moved_d != kNone) {
    refresh_rest_lengths(m_, moved_d, mat_.kr);
    for (const auto& sp : rr_.split_nodes)
      if (sp.first == moved_d) refresh_rest_lengths(m_, sp.second, mat_.kr);
  }
  if (q != kNone && !contains(displaced_, q)) displaced_.push_back(q);
  for (const auto& sp : rr_.split_nodes) displaced_.push_back(sp.second);
  stats_.nodes_created += m_.node_count() - n0;
  stats_.faces_created += m_.face_count() - f0;
  ++stats_.transitions;
  note_point(cfg_.home_on_surface ? ex.home : ex.pos);
  transitions_.push_back({left, entered, ex.node, ex.pos, q});
  if (h == kNone) {
    phase_ = Phase::kOffMesh;
    region_.clear();
    ring_.clear();
    return;
  }
  mat_ = hm;
  entry_ = ex.node ? Entry::kNode : Entry::kEdge;
  t_entry_ = t;
  phase_ = Phase::kCutting;
  moved_in_ = false;
  const std::size_t nh = ex.node ? 3 : 4;
  read_ring(tip, std::span<const Index>(rr_.faces).last(nh), ex.node ? 5 : 6);
  last_ = ex.node ? Bary{1, 0, 0} : Bary{1 - t, t, 0};
  if (!contains(displaced_, tip)) displaced_.push_back(tip);
  place_tip(last_);
}

std::size_t CutSession::advance(const Vec3d& tool) {
  transitions_.clear();
  displaced_.clear();
  moved_faces_.clear();
  if (!active() || !core::is_finite(tool)) return 0;
  std::size_t count = 0;
  Exit ex;
  while (count < cfg_.max_transitions_per_advance && active()) {
    if (!step_exit(tool, ex)) break;
    transition(ex);
    ++count;
  }
  return count;
}

void CutSession::end() {
  transitions_.clear();
  displaced_.clear();
  moved_faces_.clear();
  if (phase_ == Phase::kCutting) {
    place_tip(last_);  // D (= D', bound together) stays where the tool left the face ([0119])
    note_point(geo(ring_[0]));
    transitions_.push_back({entry_ == Entry::kEdge ? Figure::k18C : Figure::k18D, Figure::kNoFigure, false,
                            m_.position[ring_[0]], ring_[0]});
  }
  phase_ = Phase::kIdle;
  region_.clear();
  ring_.clear();
  have_point_ = false;
}

}  // namespace hapticsim::cutting
