#include "app/patch_download.hpp"

#include <cmath>

namespace hapticsim::fw {
namespace {

namespace p = hapticsim::protocol;
using V = core::Vec3<float>;

V vec(const std::array<float, 3>& a) { return V{a[0], a[1], a[2]}; }

bool finite_nonneg(float v) { return std::isfinite(v) && v >= 0.0f; }

PatchLoadResult refuse(PatchField f, int index) { return {false, f, index}; }

// A refusal once the back buffer is being filled: the download is abandoned, nothing becomes pending.
PatchLoadResult refuse(PatchContactEngine& engine, PatchField f, int index) {
  engine.abandon_load();
  return {false, f, index};
}

// The store's whole-patch checks name core fields; the fault names the download's array and element.
PatchLoadResult from_core(const core::Status& s, int board_nodes) {
  switch (s.field) {
    case core::Field::kFaceNodes:
    case core::Field::kFaceFriction:
    case core::Field::kFaceId: return {false, PatchField::kFace, s.index};
    case core::Field::kNodePosition:
    case core::Field::kNodeHome:
    case core::Field::kNodeMass:
    case core::Field::kHomeSpring:
    case core::Field::kNodeId:
      return s.index >= board_nodes ? PatchLoadResult{false, PatchField::kRing, s.index - board_nodes}
                                    : PatchLoadResult{false, PatchField::kNode, s.index};
    case core::Field::kSpringNodes:
    case core::Field::kSpringParams:
    case core::Field::kReturnSpringParams: return {false, PatchField::kSpring, s.index};
    default: return {false, PatchField::kCounts, -1};
  }
}

}  // namespace

const char* patch_field_name(PatchField f) {
  switch (f) {
    case PatchField::kNone: return "none";
    case PatchField::kFeatures: return "features";
    case PatchField::kCounts: return "counts";
    case PatchField::kNode: return "nodes";
    case PatchField::kSpring: return "springs";
    case PatchField::kFace: return "faces";
    case PatchField::kRing: return "ring";
    case PatchField::kContactFace: return "contact_face";
    case PatchField::kSpringLaw: return "spring_law";
  }
  return "?";
}

PatchLoadResult load_patch_download(const p::PatchDownload& m, PatchContactEngine& engine,
                                    std::uint16_t built_features, float damping_gain) {
  if ((m.features & ~built_features) != 0) return refuse(PatchField::kFeatures, -1);
  const int n = m.node_count;
  const int r = m.ring_count;
  if (n < 1 || n + r > kPatchMaxNodes || r > kPatchMaxRing || m.face_count < 1 ||
      m.spring_count > kPatchMaxSprings || m.face_count > kPatchMaxFaces) {
    return refuse(PatchField::kCounts, -1);
  }
  if (!(std::isfinite(m.origin[0]) && std::isfinite(m.origin[1]) && std::isfinite(m.origin[2]))) {
    return refuse(PatchField::kCounts, -1);
  }
  if (!(std::isfinite(damping_gain) && damping_gain >= 0.0f)) damping_gain = 1.0f;
  // [0130]: 0 is Hooke's law, else the power law's exponent; claims 10-12, 40-44: a return scale > 0 gives every
  // spring a return half-spring of that many times its constants, and the haptic force comes from those.
  const bool power_law = m.spring_power > 0.0f;
  if (power_law && !(m.spring_power >= 1.0f && m.spring_power <= 10.0f)) return refuse(PatchField::kSpringLaw, -1);
  const float ret_scale = m.return_scale;
  if (!(std::isfinite(ret_scale) && ret_scale >= 0.0f)) return refuse(PatchField::kSpringLaw, -1);

  PatchContactEngine::PatchT& patch = engine.begin_load();
  for (int i = 0; i < n; ++i) {
    const p::PatchNode& pn = m.nodes[static_cast<std::size_t>(i)];
    if (!finite_nonneg(pn.home_k_s) || !finite_nonneg(pn.home_k_d)) return refuse(engine, PatchField::kNode, i);
    core::NodeInit<float> ni;
    ni.position = vec(pn.pos);
    ni.home = vec(pn.home);
    ni.mass = pn.mass;
    ni.home_spring = {pn.home_k_s, pn.home_k_d * damping_gain, 0.0f};
    ni.fixed = false;
    ni.id = static_cast<int>(pn.id);  // the decoder keeps it <= INT32_MAX; the store refuses a repeated one
    if (!patch.add_node(ni).ok()) return refuse(engine, PatchField::kNode, i);
  }
  for (int k = 0; k < r; ++k) {
    const p::RingNode& rn = m.ring[static_cast<std::size_t>(k)];
    core::NodeInit<float> ni;
    ni.position = vec(rn.pos);
    ni.home = ni.position;
    ni.mass = 1.0f;  // held: never integrated
    ni.home_spring = {0.0f, 0.0f, 0.0f};
    ni.fixed = true;
    ni.id = -1;
    if (!patch.add_node(ni).ok()) return refuse(engine, PatchField::kRing, k);
  }
  for (int s = 0; s < m.spring_count; ++s) {
    const p::PatchSpring& ps = m.springs[static_cast<std::size_t>(s)];
    // `a` must be simulated here: a spring between two held ring nodes would never act on the patch.
    if (ps.a >= n || ps.b >= n + r || ps.a == ps.b) return refuse(engine, PatchField::kSpring, s);
    if (!finite_nonneg(ps.k_s) || !finite_nonneg(ps.k_d)) return refuse(engine, PatchField::kSpring, s);
    const core::SpringParams<float> fwd{ps.k_s, ps.k_d * damping_gain, ps.rest};
    const core::SpringParams<float> ret = ret_scale > 0.0f ? core::SpringParams<float>{ps.k_s * ret_scale,
                                                                                          ps.k_d * damping_gain * ret_scale, ps.rest}
                                                           : fwd;
    if (!patch.add_spring(ps.a, ps.b, fwd, ret).ok()) {
      return refuse(engine, PatchField::kSpring, s);
    }
  }
  const bool friction = (m.features & p::feature_bits::kFriction) != 0;
  const float mu = friction ? m.friction : 0.0f;
  for (int f = 0; f < m.face_count; ++f) {
    const p::PatchFace& pf = m.faces[static_cast<std::size_t>(f)];
    if (!patch.add_face(pf.n[0], pf.n[1], pf.n[2], mu, static_cast<int>(pf.id)).ok()) {
      return refuse(engine, PatchField::kFace, f);
    }
  }
  if (m.contact_face >= m.face_count) return refuse(engine, PatchField::kContactFace, m.contact_face);
  if (power_law && !patch.set_law(core::ForceLaw::kPower, m.spring_power).ok()) {
    return refuse(engine, PatchField::kSpringLaw, -1);
  }

  PatchMeta meta;
  meta.patch_id = m.patch_id;
  meta.origin = vec(m.origin);
  meta.contact_face = m.contact_face;
  meta.board_nodes = n;
  meta.ring_nodes = r;
  // A patch without the cutting feature never cuts ([0112]: only a cuttable material under a cutting tool);
  // one with it uses its own threshold, or the register's when it gives none.
  const bool cuts = (m.features & p::feature_bits::kCutting) != 0;
  meta.cut_threshold_n = cuts ? m.cut_threshold : kPatchDoesNotCut;
  meta.cut_release = cuts ? 1.0f - 0.01f * static_cast<float>(m.cut_hysteresis) : 1.0f;
  meta.cut_keep = cuts ? 1.0f - 0.01f * static_cast<float>(m.cut_give) : 1.0f;
  meta.return_feedback = ret_scale > 0.0f;
  const core::Status st = engine.commit(meta);
  if (!st.ok()) return from_core(st, n);
  return {};
}

}  // namespace hapticsim::fw
