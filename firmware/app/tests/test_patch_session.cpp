// Patch download, the engine on the patch and the streams, end to end through the bus endpoint: frames in
// through the generated codec (multi-frame patch_download), frames out decoded with the same codec.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <array>
#include <cmath>
#include <cstdio>
#include <span>
#include <vector>

#include "app/bus_endpoint.hpp"
#include "app/patch_download.hpp"
#include "protocol/node_stream.hpp"

namespace core = hapticsim::core;
namespace fw = hapticsim::fw;
namespace p = hapticsim::protocol;

namespace {

constexpr float kSpacing = 0.005f;

// The host id of grid node (i, j): as a host mesh would number it, not the patch's order.
std::uint32_t grid_node_id(int i, int j) { return 500u + static_cast<std::uint32_t>(7 * j + i); }

// A 5 x 5 grid sheet in z = 0 (outward normal +z): the inner 3 x 3 nodes are board nodes, the 16 around them
// the held ring. Every cell is two counter-clockwise faces; the contact face is the centre node's cell.
p::PatchDownload grid_patch(std::uint8_t id, float ks = 200.0f, float home_ks = 20.0f, float mass = 0.002f,
                            float spacing = kSpacing, float kd = 0.0f, float home_kd = 0.01f) {
  p::PatchDownload m{};
  m.patch_id = id;
  m.origin = {0.1f, 0.0f, 0.0f};
  int index[5][5];
  int n = 0, r = 0;
  for (int j = 1; j < 4; ++j) {
    for (int i = 1; i < 4; ++i) index[j][i] = n++;
  }
  for (int j = 0; j < 5; ++j) {
    for (int i = 0; i < 5; ++i) {
      if (i == 0 || j == 0 || i == 4 || j == 4) index[j][i] = 9 + r++;
    }
  }
  for (int j = 0; j < 5; ++j) {
    for (int i = 0; i < 5; ++i) {
      const std::array<float, 3> x{spacing * static_cast<float>(i - 2), spacing * static_cast<float>(j - 2), 0.0f};
      const int k = index[j][i];
      if (k < 9) {
        m.nodes[static_cast<std::size_t>(k)] = p::PatchNode{x, x, mass, home_ks, home_kd, grid_node_id(i, j)};
      } else {
        m.ring[static_cast<std::size_t>(k - 9)] = p::RingNode{static_cast<std::uint8_t>(k), x};
      }
    }
  }
  m.node_count = 9;
  m.ring_count = 16;
  auto spring = [&](int a, int b) {
    if (a >= 9 && b >= 9) return;
    if (a >= 9) std::swap(a, b);
    p::PatchSpring& s = m.springs[m.spring_count++];
    s.a = static_cast<std::uint8_t>(a);
    s.b = static_cast<std::uint8_t>(b);
    s.k_s = ks;
    s.k_d = kd;
    s.rest = 0.0f;  // filled below from the geometry
  };
  for (int j = 0; j < 5; ++j) {
    for (int i = 0; i < 5; ++i) {
      if (i + 1 < 5) spring(index[j][i], index[j][i + 1]);
      if (j + 1 < 5) spring(index[j][i], index[j + 1][i]);
      if (i + 1 < 5 && j + 1 < 5) spring(index[j][i], index[j + 1][i + 1]);
    }
  }
  for (std::size_t s = 0; s < m.spring_count; ++s) {
    const bool diagonal = [&] {
      auto pos = [&](int k) { return k < 9 ? m.nodes[static_cast<std::size_t>(k)].pos : m.ring[static_cast<std::size_t>(k - 9)].pos; };
      const auto a = pos(m.springs[s].a), b = pos(m.springs[s].b);
      return std::fabs(a[0] - b[0]) > 1e-6f && std::fabs(a[1] - b[1]) > 1e-6f;
    }();
    m.springs[s].rest = diagonal ? spacing * std::sqrt(2.0f) : spacing;
  }
  for (int j = 0; j < 4; ++j) {
    for (int i = 0; i < 4; ++i) {
      if (i == 2 && j == 2) m.contact_face = m.face_count;  // the cell up-right of the centre node
      m.faces[m.face_count] = p::PatchFace{{static_cast<std::uint8_t>(index[j][i]), static_cast<std::uint8_t>(index[j][i + 1]),
                                             static_cast<std::uint8_t>(index[j + 1][i + 1])}, 1000u + m.face_count};
      ++m.face_count;
      m.faces[m.face_count] = p::PatchFace{{static_cast<std::uint8_t>(index[j][i]), static_cast<std::uint8_t>(index[j + 1][i + 1]),
                                             static_cast<std::uint8_t>(index[j + 1][i])}, 1000u + m.face_count};
      ++m.face_count;
    }
  }
  m.features = p::feature_bits::kStickyNode;
  return m;
}

struct Rig {
  fw::PatchBuffers buffers{};
  fw::PatchContactEngine engine{buffers};
  fw::BuildInfo build{0x000102u, 0xC0FFEE11u, 10000u};
  fw::FirmwareApp app{engine, build};
  fw::BusEndpoint ep{app, build, p::Profile::kFd, &engine};
  std::vector<p::Frame> out;
  // Above the sheet, just off the centre node (the sticky node) inside the contact face.
  fw::ToolState tool{{0.1f + 0.0003f, 0.0001f, 0.002f}, {0.0f, 0.0f, 1.0f}};
  std::uint8_t tid = 0;

  static void sink(void* ctx, const p::Frame& f) { static_cast<Rig*>(ctx)->out.push_back(f); }

  template <typename Msg>
  void send(const Msg& m) {
    const p::EncodeResult r = p::send(m, p::Profile::kFd, tid, [&](const p::Frame& f) { ep.on_frame(f, sink, this); });
    ASSERT_EQ(r.error, p::Error::kOk);
  }
  template <typename Msg>
  std::vector<Msg> all() const {
    std::vector<Msg> v;
    for (const p::Frame& f : out) {
      if (f.id != Msg::kId) continue;
      Msg m{};
      EXPECT_EQ(p::decode(f.bytes(), m), p::Error::kOk);
      v.push_back(m);
    }
    return v;
  }
  fw::TickOutput tick(int n = 1) {
    fw::TickOutput o{};
    for (int i = 0; i < n; ++i) {
      app.on_host_traffic();
      o = app.tick(tool);
      ep.on_tick(o, tool, sink, this);
    }
    return o;
  }
  void start() {
    app.boot(true);
    send(p::RegisterWrite{p::Register::kForceReportRate, 1, 1000});
    ASSERT_TRUE(app.command(fw::Command::kArm));
  }
  // Started, the grid sheet downloaded and taken, then the tool 2 mm into it for 200 ticks: the pressed tick.
  fw::TickOutput press_grid() {
    start();
    send(grid_patch(3));
    tick(5);
    tool.point.z = -0.002f;
    return tick(200);
  }
};

// A ring_update of ring entries first.. moved by d (m) from their download positions.
p::RingUpdate ring_update(std::uint8_t patch_id, std::uint8_t first, std::span<const std::array<float, 3>> d) {
  p::RingUpdate u{};
  u.patch_id = patch_id;
  u.first_node = first;
  u.count = static_cast<std::uint8_t>(d.size());
  u.scale = p::pack_node_deltas(d, std::span<p::NodeDelta>(u.nodes.data(), d.size()));
  return u;
}

}  // namespace

TEST(PatchSession, DownloadSwapsAtTheNextTick) {
  Rig r;
  r.start();
  const p::PatchDownload m = grid_patch(5);
  r.send(m);
  EXPECT_FALSE(r.engine.has_patch());  // the back buffer is pending, the loop has not seen it
  EXPECT_TRUE(r.engine.pending());
  r.tick();
  ASSERT_TRUE(r.engine.has_patch());
  EXPECT_EQ(r.engine.meta().patch_id, 5u);
  EXPECT_EQ(r.engine.meta().board_nodes, 9);
  EXPECT_EQ(r.engine.patch().node_count, 25);
  EXPECT_TRUE(r.engine.patch().fixed[9]);
  EXPECT_FALSE(r.engine.patch().fixed[8]);
}

TEST(PatchSession, PressingGivesAnOutwardForceAndEvents) {
  Rig r;
  r.start();
  r.send(grid_patch(3));
  r.tick(5);
  EXPECT_EQ(r.app.state(), fw::State::kReady);
  r.out.clear();
  r.tool.point.z = -0.002f;  // 2 mm into the sheet
  fw::TickOutput o = r.tick(200);
  EXPECT_EQ(o.state, fw::State::kInContact);
  EXPECT_GT(o.force.z, 0.05f);  // the tissue pushes the hand out along the outward normal
  // [0095] by default: the normal component only, along the sheet's outward normal (+z), although the sticky
  // node beside the tool point is pulled back in x by its springs (TheWholeVectorIsAnOption).
  EXPECT_EQ(r.engine.force_rendering(), core::ForceRendering::kNormal);
  EXPECT_LE(std::hypot(o.force.x, o.force.y), 1e-6f * o.force.z);
  const auto events = r.all<p::ContactEvent>();
  ASSERT_GE(events.size(), 1u);
  EXPECT_EQ(events.front().kind, p::ContactKind::kContactMade);
  EXPECT_EQ(events.front().patch_id, 3u);
  const auto reports = r.all<p::ForceReport>();
  ASSERT_FALSE(reports.empty());
  EXPECT_NEAR(reports.back().force[2], o.force.z, 2e-3f);
  EXPECT_NE(reports.back().flags & p::tool_flags::kInContact, 0u);
  // patch_state: 9 board nodes in one slice; the pressed node moved down.
  const auto states = r.all<p::PatchState>();
  ASSERT_FALSE(states.empty());
  const p::PatchState& ps = states.back();
  EXPECT_EQ(ps.count, 9u);
  float lowest = 0.0f;
  for (std::size_t k = 0; k < ps.count; ++k) lowest = std::fmin(lowest, p::unpack_node_delta(ps.nodes[k], ps.scale)[2]);
  EXPECT_LT(lowest, -0.0005f);

  // Lifting the tool ends the contact.
  r.out.clear();
  r.tool.point.z = 0.003f;
  o = r.tick(3);
  EXPECT_EQ(o.state, fw::State::kReady);
  const auto lost = r.all<p::ContactEvent>();
  ASSERT_EQ(lost.size(), 1u);
  EXPECT_EQ(lost[0].kind, p::ContactKind::kContactLost);
  EXPECT_EQ(lost[0].face, 255u);
}

// The whole net spring force as the engine's option: the same press beside the node then renders the tangential
// pull of the sticky node's springs (-x: the node follows the tool point 0.3 mm to +x) with the same normal
// component; back to the normal rendering, it is gone again. A value outside the enumeration changes nothing.
TEST(PatchSession, TheWholeVectorIsAnOption) {
  Rig r;
  const fw::TickOutput normal = r.press_grid();
  ASSERT_EQ(normal.state, fw::State::kInContact);
  ASSERT_TRUE(r.engine.set_force_rendering(core::ForceRendering::kVector));
  const fw::TickOutput vector = r.tick(200);
  EXPECT_EQ(vector.state, fw::State::kInContact);
  EXPECT_LT(vector.force.x, -0.1f * vector.force.z);
  EXPECT_NEAR(vector.force.z, normal.force.z, 1e-4f);
  EXPECT_FALSE(r.engine.set_force_rendering(static_cast<core::ForceRendering>(2)));
  EXPECT_EQ(r.engine.force_rendering(), core::ForceRendering::kVector);
  ASSERT_TRUE(r.engine.set_force_rendering(core::ForceRendering::kNormal));
  const fw::TickOutput again = r.tick(200);
  EXPECT_LE(std::hypot(again.force.x, again.force.y), 1e-6f * again.force.z);
  EXPECT_NEAR(again.force.z, normal.force.z, 1e-4f);
}

namespace {

// The grid sheet with friction coefficient `mu` on every face (0: none); press() downloads it and presses 2 mm in.
p::PatchDownload friction_patch(std::uint8_t id, float mu) {
  p::PatchDownload m = grid_patch(id);
  if (mu > 0.0f) {
    m.features |= p::feature_bits::kFriction;
    m.friction = mu;
  }
  return m;
}
void press(Rig& r, const p::PatchDownload& m) {
  r.start();
  r.send(m);
  r.tool.point.z = -0.002f;
  r.tick(300);
  ASSERT_EQ(r.app.state(), fw::State::kInContact);
}

}  // namespace

// [0130] friction on the board: the same press and slide on the same sheet with and without a friction coefficient.
// The difference of the two forces is block 650's friction: against the sliding direction, mu times the normal
// force while sliding (regularised below ~1 mm/s), and gone once the tool has been still for a while (the velocity
// estimate's low pass, time constant 5 ms, decays). Poses arrive every 10th tick, as QEMU's 1 kHz samples do.
TEST(PatchSession, SlidingOnAFrictionFaceFeelsFrictionAgainstTheMotion) {
  constexpr float kMu = 0.5f;
  Rig with, without;
  press(with, friction_patch(4, kMu));
  press(without, friction_patch(4, 0.0f));
  // At rest: no friction.
  EXPECT_NEAR(with.tick().force.x, without.tick().force.x, 1e-5f);
  // Slide +x at 20 mm/s for 20 ms (0.4 mm: within the contact face), one pose every 10 ticks.
  fw::TickOutput a{}, b{};
  float worst_dir = -1e9f;  // the largest x-difference while sliding
  for (int k = 0; k < 200; ++k) {
    if (k % 10 == 0) with.tool.point.x = without.tool.point.x = 0.1003f + 2e-6f * static_cast<float>(k + 10);
    a = with.tick();
    b = without.tick();
    if (k >= 50) worst_dir = std::fmax(worst_dir, a.force.x - b.force.x);  // never along the motion
  }
  ASSERT_GT(b.normal_n, 0.05f);
  const float friction_x = a.force.x - b.force.x;
  EXPECT_LT(friction_x, -0.8f * kMu * b.normal_n);  // |F_t| = mu F_n s / (s + 1 mm/s), s ~ 20 mm/s
  EXPECT_GT(friction_x, -1.05f * kMu * b.normal_n);
  EXPECT_LT(worst_dir, 0.0f);
  EXPECT_NEAR(a.force.y - b.force.y, 0.0f, 0.05f * kMu * b.normal_n);  // nothing across the motion
  // Still again: the velocity estimate decays (50 ms = 10 time constants) and the friction with it.
  a = with.tick(500);
  b = without.tick(500);
  EXPECT_NEAR(a.force.x, b.force.x, 0.01f * kMu * b.normal_n);
}

// The velocity estimate does not span ticks the engine did not follow: a patch dropped (clear_fault drops it) while
// the tool moves 0.8 mm, then the same friction patch again, gives no friction on the still tool; nor does a move of
// more than 1 mm within one tick (a jump, not a hand's motion).
TEST(PatchSession, FrictionVelocityRestartsAfterAGap) {
  constexpr float kMu = 0.5f;
  Rig with, without;
  for (Rig* r : {&with, &without}) {
    p::PatchDownload m = friction_patch(6, r == &with ? kMu : 0.0f);
    press(*r, m);
    r->engine.clear();
    r->tool.point.x += 0.0008f;
    r->tick(5);  // no patch: nothing touches
    m.patch_id = 7;
    r->send(m);
  }
  for (int k = 0; k < 20; ++k) {
    const fw::TickOutput a = with.tick();
    const fw::TickOutput b = without.tick();
    ASSERT_EQ(a.state, fw::State::kInContact);
    EXPECT_NEAR(a.force.x, b.force.x, 1e-4f) << "tick " << k;
  }
  // A 2 mm jump within one tick on the running patch: the estimate restarts instead of reading 20 m/s.
  with.tool.point.x += 0.002f;
  without.tool.point.x += 0.002f;
  const fw::TickOutput a = with.tick();
  const fw::TickOutput b = without.tick();
  EXPECT_NEAR(a.force.x, b.force.x, 1e-4f);
}

TEST(PatchSession, SlidingOffTheEdgeIsLeavingThePatchOnce) {
  Rig r;
  r.start();
  r.send(grid_patch(1));
  r.tool.point.z = -0.001f;
  r.tick(20);
  ASSERT_EQ(r.app.state(), fw::State::kInContact);
  r.out.clear();
  // Beyond the sheet (x > 10 mm from the origin) but still under its plane.
  for (int i = 0; i < 40; ++i) {
    r.tool.point.x = 0.1f + 0.0015f + 0.0004f * static_cast<float>(i);
    r.tick();
  }
  const auto ev = r.all<p::ContactEvent>();
  int leaving = 0;
  for (const auto& e : ev) {
    if (e.kind == p::ContactKind::kLeavingPatch) {
      ++leaving;
      EXPECT_EQ(e.face, 255u);
    }
    EXPECT_NE(e.kind, p::ContactKind::kContactLost);
  }
  EXPECT_EQ(leaving, 1);
  EXPECT_EQ(r.app.state(), fw::State::kInContact);  // still rendering on the last face
  const fw::Vec3f f = r.app.output_stage().last_output();
  EXPECT_TRUE(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.z));
}

TEST(PatchSession, BadPatchIsRefusedWithTheOffendingIndex) {
  struct Case {
    const char* what;
    void (*spoil)(p::PatchDownload&);
    int detail;
  };
  const Case cases[] = {
      {"spring index beyond the ring", [](p::PatchDownload& m) { m.springs[5].b = 60; }, 5},
      {"spring between a node and itself", [](p::PatchDownload& m) { m.springs[7].b = m.springs[7].a; }, 7},
      {"spring from a ring node", [](p::PatchDownload& m) { m.springs[2].a = 12; }, 2},
      {"negative stiffness", [](p::PatchDownload& m) { m.springs[11].k_s = -1.0f; }, 11},
      {"zero mass", [](p::PatchDownload& m) { m.nodes[4].mass = 0.0f; }, 4},
      {"negative home damping", [](p::PatchDownload& m) { m.nodes[6].home_k_d = -0.5f; }, 6},
      {"face index beyond the patch", [](p::PatchDownload& m) { m.faces[9].n[1] = 40; }, 9},
      {"degenerate face", [](p::PatchDownload& m) { m.faces[4].n[2] = m.faces[4].n[0]; }, 4},
      {"contact face beyond the faces", [](p::PatchDownload& m) { m.contact_face = 40; }, 40},
      {"feature the image lacks", [](p::PatchDownload& m) { m.features |= p::feature_bits::kJaw; }, 255},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    Rig r;
    r.start();
    r.send(grid_patch(1));
    r.tick();
    ASSERT_TRUE(r.engine.has_patch());
    r.out.clear();
    p::PatchDownload bad = grid_patch(2);
    c.spoil(bad);
    r.send(bad);
    const auto faults = r.all<p::Fault>();
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_EQ(faults[0].detail, c.detail);
    EXPECT_NE(faults[0].raised & p::fault_bits::kPatchInvalid, 0u);
    EXPECT_EQ(faults[0].state, p::BoardState::kFault);
    EXPECT_EQ(r.app.state(), fw::State::kFault);
    r.tick();
    EXPECT_EQ(r.engine.meta().patch_id, 1u);  // the bad patch never ran
    EXPECT_EQ(r.app.output_stage().last_output().z, 0.0f);
  }
}

TEST(PatchSession, NonFiniteValuesAreRefusedByTheLoaderAndOnTheWire) {
  // The codec cannot encode NaN/Inf, so the loader is checked directly ...
  fw::PatchBuffers buffers{};
  fw::PatchContactEngine engine{buffers};
  p::PatchDownload m = grid_patch(1);
  m.nodes[6].home_k_s = NAN;
  fw::PatchLoadResult res = fw::load_patch_download(m, engine, p::feature_bits::kAll, 1.0f);
  EXPECT_FALSE(res.ok);
  EXPECT_EQ(res.field, fw::PatchField::kNode);
  EXPECT_EQ(res.index, 6);
  m = grid_patch(1);
  m.springs[3].k_d = INFINITY;
  res = fw::load_patch_download(m, engine, p::feature_bits::kAll, 1.0f);
  EXPECT_EQ(res.field, fw::PatchField::kSpring);
  EXPECT_EQ(res.index, 3);
  EXPECT_FALSE(engine.pending());
  EXPECT_STREQ(fw::patch_field_name(res.field), "springs");

  // ... and a raw transfer with an infinite k_d (intact CRC) gets the fault reply too.
  Rig r;
  r.start();
  std::array<std::uint8_t, p::PatchDownload::kMaxSize> buf{};
  const p::EncodeResult enc = p::encode(grid_patch(2), std::span<std::uint8_t>(buf));
  ASSERT_EQ(enc.error, p::Error::kOk);
  // 21 header bytes, 9 nodes of 24 bytes, then springs of 12 bytes: spring 3's k_d follows a, b and k_s.
  const std::size_t off = 21 + 9 * 24 + 3 * 12 + 2 + 4;
  const std::uint32_t inf = 0x7F800000u;
  for (int k = 0; k < 4; ++k) buf[off + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(inf >> (8 * k));
  p::Segmenter seg(p::PatchDownload::kId, std::span<const std::uint8_t>(buf.data(), enc.size), 0, p::Profile::kFd);
  p::Frame f{};
  while (seg.next(f)) r.ep.on_frame(f, Rig::sink, &r);
  const auto faults = r.all<p::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_NE(faults[0].raised & p::fault_bits::kPatchInvalid, 0u);
  EXPECT_EQ(r.app.state(), fw::State::kFault);
}

TEST(PatchSession, RingUpdateMovesTheHeldNodes) {
  Rig r;
  r.start();
  r.send(grid_patch(4));
  r.tick();
  const std::array<float, 3> d[3] = {{0, 0, -0.001f}, {0, 0, -0.0012f}, {0, 0, 0.0005f}};
  p::RingUpdate u = ring_update(4, 2, d);
  const float before = r.engine.patch().pos[9 + 3].z;
  r.send(u);
  EXPECT_NEAR(r.engine.patch().pos[9 + 3].z, before - 0.0012f, 1e-5f);
  EXPECT_NEAR(r.engine.patch().pos[9 + 2].z, before - 0.001f, 1e-5f);
  // A stale ring (another patch id) is ignored; one beyond the ring is a patch fault.
  u.patch_id = 9;
  r.send(u);
  EXPECT_EQ(r.app.state(), fw::State::kReady);
  u.patch_id = 4;
  u.first_node = 15;
  r.out.clear();
  r.send(u);
  EXPECT_EQ(r.app.state(), fw::State::kFault);
  const auto faults = r.all<p::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].detail, 17u);
}

TEST(PatchSession, HandOffWhileInContactKeepsTheContact) {
  Rig r;
  r.start();
  r.send(grid_patch(1));
  r.tool.point.z = -0.0015f;
  const fw::TickOutput before = r.tick(100);
  ASSERT_EQ(before.state, fw::State::kInContact);
  r.out.clear();
  r.send(grid_patch(2));
  const fw::TickOutput after = r.tick(1);
  EXPECT_EQ(r.engine.meta().patch_id, 2u);
  EXPECT_EQ(after.state, fw::State::kInContact);
  for (const auto& e : r.all<p::ContactEvent>()) EXPECT_NE(e.kind, p::ContactKind::kContactMade);
  // The slew limit bounds the step whatever the new patch's first tick computes.
  EXPECT_LE(std::fabs(after.force.z - before.force.z), 500.0f * 1e-4f + 1e-5f);
}

// The same patch again with its nodes in another order (as a host's next patch numbers them): nodes and faces are
// permuted, the springs and faces renumbered, the origin moved; the host ids stay with their nodes.
p::PatchDownload reordered(const p::PatchDownload& m, std::uint8_t id) {
  p::PatchDownload out = m;
  out.patch_id = id;
  const int n = m.node_count;
  std::array<std::uint8_t, 64> to{};  // old index -> new index (board nodes reversed, ring kept)
  for (int k = 0; k < n + m.ring_count; ++k) to[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(k < n ? n - 1 - k : k);
  for (int k = 0; k < n; ++k) out.nodes[to[static_cast<std::size_t>(k)]] = m.nodes[static_cast<std::size_t>(k)];
  for (std::size_t s = 0; s < m.spring_count; ++s) {
    out.springs[s].a = to[m.springs[s].a];
    out.springs[s].b = to[m.springs[s].b];
  }
  for (std::size_t f = 0; f < m.face_count; ++f) {
    const std::size_t g = m.face_count - 1 - f;  // faces reversed too
    for (int c = 0; c < 3; ++c) out.faces[g].n[static_cast<std::size_t>(c)] = to[m.faces[f].n[static_cast<std::size_t>(c)]];
    out.faces[g].id = m.faces[f].id;
  }
  out.contact_face = static_cast<std::uint8_t>(m.face_count - 1 - m.contact_face);
  // Around another origin (the host puts it at the contact face): the same workspace geometry, other numbers.
  constexpr float kShift = 0.004f;
  out.origin[0] += kShift;
  for (std::size_t k = 0; k < out.node_count; ++k) {
    out.nodes[k].pos[0] -= kShift;
    out.nodes[k].home[0] -= kShift;
  }
  for (std::size_t k = 0; k < out.ring_count; ++k) out.ring[k].pos[0] -= kShift;
  return out;
}

// A hand-off in contact keeps the board's state by host id (protocol 2.2, core/patch_store.hpp): the free nodes
// keep the positions the board gave them, not the host's older copy (here: the undeformed download), and the
// sticky node stays the same mesh node, so the force does not step at the swap. The new patch numbers its nodes
// differently: an index-based carry-over would scramble the sheet.
TEST(PatchSession, HandOffInContactCarriesTheBoardsStateByHostId) {
  Rig r;
  r.start();
  const p::PatchDownload first = grid_patch(1);
  r.send(first);
  r.tool.point.z = -0.0015f;
  const fw::TickOutput before = r.tick(300);
  ASSERT_EQ(before.state, fw::State::kInContact);
  std::array<core::Vec3<float>, 9> shape{};
  for (int k = 0; k < 9; ++k) shape[static_cast<std::size_t>(k)] = r.engine.displacement(k);
  ASSERT_LT(shape[4].z, -1e-3f);  // the centre node (the sticky node) is pressed in
  r.send(reordered(first, 2));    // the host's copy: flat, as downloaded
  const fw::TickOutput after = r.tick(1);
  ASSERT_EQ(r.engine.meta().patch_id, 2u);
  EXPECT_EQ(after.state, fw::State::kInContact);
  for (int k = 0; k < 9; ++k) {
    const core::Vec3<float> d = r.engine.displacement(8 - k);
    const core::Vec3<float> want = shape[static_cast<std::size_t>(k)];
    EXPECT_NEAR(d.x, want.x, 2e-5f) << "node id " << first.nodes[static_cast<std::size_t>(k)].id;
    EXPECT_NEAR(d.y, want.y, 2e-5f) << "node id " << first.nodes[static_cast<std::size_t>(k)].id;
    EXPECT_NEAR(d.z, want.z, 2e-5f) << "node id " << first.nodes[static_cast<std::size_t>(k)].id;
  }
  // Well inside the slew limit's per-tick bound (0.05 N): no step to hide.
  EXPECT_NEAR(after.force.z, before.force.z, 2e-3f);
}

// The block 540 fast path caches the contact face's home plane (core/face_tracking.hpp, HomeFaceCache); a new
// patch has new home positions under the same face index, so the swap must drop the cache: a sheet handed over
// 3 mm lower leaves the tool 1.5 mm above it, and contact ends instead of being found on the old plane.
TEST(PatchSession, HandOffUsesTheNewPatchsHomeSurface) {
  Rig r;
  r.start();
  r.send(grid_patch(1));
  r.tool.point.z = -0.0015f;
  ASSERT_EQ(r.tick(100).state, fw::State::kInContact);
  p::PatchDownload lower = grid_patch(2);
  for (std::size_t i = 0; i < lower.node_count; ++i) {
    lower.nodes[i].pos[2] -= 0.003f;
    lower.nodes[i].home[2] -= 0.003f;
  }
  for (std::size_t k = 0; k < lower.ring_count; ++k) lower.ring[k].pos[2] -= 0.003f;
  r.out.clear();
  r.send(lower);
  const fw::TickOutput after = r.tick(3);
  EXPECT_EQ(r.engine.meta().patch_id, 2u);
  EXPECT_EQ(after.state, fw::State::kReady);
  bool lost = false;
  for (const auto& e : r.all<p::ContactEvent>()) lost = lost || e.kind == p::ContactKind::kContactLost;
  EXPECT_TRUE(lost);
}

TEST(PatchSession, CutStartsAboveTheThresholdAndStopsBelowTheRelease) {
  if (!fw::kFeatureCutting) GTEST_SKIP() << "cutting is switched off in this build";
  Rig r;
  r.start();
  p::PatchDownload m = grid_patch(7);
  m.features |= p::feature_bits::kCutting;
  m.cut_threshold = 0.05f;
  m.cut_give = 50;
  r.send(m);
  r.tool.point.z = -0.003f;
  r.tick(300);
  auto cuts = r.all<p::CutEvent>();
  ASSERT_GE(cuts.size(), 2u);
  EXPECT_EQ(cuts[0].kind, p::CutKind::kThresholdCrossed);
  EXPECT_EQ(cuts[1].kind, p::CutKind::kCutStart);
  EXPECT_EQ(cuts[1].patch_id, 7u);
  EXPECT_GT(cuts[1].force, 0.05f * 0.5f - 1e-3f);  // m.cut_give = 50: half the force while cutting
  EXPECT_EQ(r.app.cut_count(), 1u);
  r.out.clear();
  r.tool.point.z = 0.003f;  // lifted: contact ends, the cut stops
  r.tick(3);
  cuts = r.all<p::CutEvent>();
  ASSERT_EQ(cuts.size(), 1u);
  EXPECT_EQ(cuts[0].kind, p::CutKind::kCutStop);
}

// [0117]: the cut stops when the force falls below the threshold (cut_hysteresis 0, the default); with a
// hysteresis of 20 % it goes on down to 0.8 x the threshold. The press eases off to 0.9 x the threshold.
TEST(PatchSession, CutStopsBelowTheThresholdUnlessTheMaterialAsksForAHysteresis) {
  if (!fw::kFeatureCutting) GTEST_SKIP() << "cutting is switched off in this build";
  for (const std::uint8_t hysteresis : {std::uint8_t{0}, std::uint8_t{20}}) {
    Rig r;
    r.start();
    p::PatchDownload m = grid_patch(7);
    m.features |= p::feature_bits::kCutting;
    m.cut_hysteresis = hysteresis;
    r.send(m);
    r.tool.point.z = -0.001f;
    float depth = 0.001f;
    fw::TickOutput o = r.tick(100);
    ASSERT_EQ(o.state, fw::State::kInContact);
    const float thr = 1.2f * o.cut_force_n;  // a threshold 20 % above the force at 1 mm
    m.cut_threshold = thr;
    r.send(m);
    while (!o.cutting && depth < 0.004f) {
      depth += 2e-5f;
      r.tool.point.z = -depth;
      o = r.tick(20);
    }
    ASSERT_TRUE(o.cutting) << "hysteresis " << int{hysteresis};
    while (o.cut_force_n > 0.9f * thr && depth > 0.0f) {
      depth -= 2e-6f;
      r.tool.point.z = -depth;
      o = r.tick(20);
    }
    ASSERT_GT(o.cut_force_n, 0.8f * thr);
    EXPECT_EQ(o.cutting, hysteresis != 0) << "hysteresis " << int{hysteresis};
  }
}

// [0112]: a patch without the cutting feature never cuts, even pressed far past the board's cut_threshold register
// (a patch with the feature and no threshold of its own would use the register).
TEST(PatchSession, APatchWithoutCuttingNeverCuts) {
  if (!fw::kFeatureCutting) GTEST_SKIP() << "cutting is switched off in this build";
  Rig r;
  r.start();
  p::PatchDownload m = grid_patch(9);
  m.features = static_cast<std::uint16_t>(m.features & ~p::feature_bits::kCutting);
  m.cut_threshold = 0.0f;
  r.send(m);
  r.tool.point.z = -0.02f;  // deep: the force passes the register's default threshold
  r.tick(300);
  EXPECT_TRUE(r.all<p::CutEvent>().empty());
  EXPECT_EQ(r.app.cut_count(), 0u);
  EXPECT_GT(r.app.output_stage().last_output().z, 3.0f);  // the whole force, no cut feedback drop
}

TEST(PatchSession, StiffLightPatchStaysFiniteAndLimited) {
  Rig r;
  r.start();
  r.send(grid_patch(1, 1.0e5f, 1.0e4f, 1.0e-5f));
  r.tool.point.z = -0.02f;  // 20 mm: a large penetration into very stiff tissue
  for (int i = 0; i < 300; ++i) {
    const fw::TickOutput o = r.tick();
    ASSERT_TRUE(std::isfinite(o.force.x) && std::isfinite(o.force.y) && std::isfinite(o.force.z));
    ASSERT_LE(std::sqrt(o.force.x * o.force.x + o.force.y * o.force.y + o.force.z * o.force.z), 8.0f + 1e-4f);
  }
  EXPECT_EQ(r.app.fault_flags() & hapticsim::protocol::fault_bits::kNonFinite, 0u);
  EXPECT_GT(r.app.output_stage().last_output().z, 1.0f);
}

TEST(PatchSession, ClassicProfileReassemblesThePatchToo) {
  fw::PatchBuffers buffers{};
  fw::PatchContactEngine engine{buffers};
  fw::BuildInfo build{1u, 2u, 10000u};
  fw::FirmwareApp app{engine, build};
  fw::BusEndpoint ep{app, build, p::Profile::kClassic, &engine};
  std::uint8_t tid = 0;
  int frames = 0;
  const p::EncodeResult res = p::send(grid_patch(8), p::Profile::kClassic, tid, [&](const p::Frame& f) {
    ++frames;
    ep.on_frame(f, [](void*, const p::Frame&) {}, nullptr);
  });
  ASSERT_EQ(res.error, p::Error::kOk);
  EXPECT_GT(frames, 50);
  app.boot(true);
  app.tick(fw::ToolState{});
  ASSERT_TRUE(engine.has_patch());
  EXPECT_EQ(engine.meta().patch_id, 8u);
}

TEST(PatchSession, StreamsFollowTheirRateRegisters) {
  Rig r;
  r.start();
  r.send(p::RegisterWrite{p::Register::kToolStateRate, 2, 100});
  r.send(p::RegisterWrite{p::Register::kPatchStateRate, 3, 0});  // 0 stops the stream
  r.send(grid_patch(1));
  r.out.clear();
  r.tick(1000);  // 0.1 s
  EXPECT_EQ(r.all<p::ToolState>().size(), 10u);
  EXPECT_TRUE(r.all<p::PatchState>().empty());
  EXPECT_EQ(r.all<p::ForceReport>().size(), 100u);  // 1 kHz, set by start()
  const p::ToolState ts = r.all<p::ToolState>().back();
  EXPECT_NEAR(ts.point[0], r.tool.point.x, 1e-5f);
  EXPECT_NEAR(ts.axis[2], 1.0f, 1e-4f);
}

TEST(PatchSession, PatchStateIsRoundRobinWhenFewerNodesPerUpdate) {
  Rig r;
  r.start();
  r.send(p::RegisterWrite{p::Register::kNodesPerUpdate, 2, 4});
  r.send(grid_patch(1));
  r.out.clear();
  r.tick(40);  // 1 kHz: four updates
  const auto states = r.all<p::PatchState>();
  ASSERT_GE(states.size(), 4u);
  // 9 nodes, 4 per update: 0-3, 4-7, 8 + 0-2 (split at the wrap), ...
  EXPECT_EQ(states[0].first_node, 0u);
  EXPECT_EQ(states[0].count, 4u);
  EXPECT_EQ(states[1].first_node, 4u);
  EXPECT_EQ(states[2].first_node, 8u);
  EXPECT_EQ(states[2].count, 1u);
  EXPECT_EQ(states[3].first_node, 0u);
  EXPECT_EQ(states[3].count, 3u);
  EXPECT_EQ(states[2].seq, states[3].seq);  // slices of one update share its number
}

TEST(PatchSession, SlidingAcrossAnEdgeChangesTheFace) {
  Rig r;
  r.start();
  r.send(grid_patch(1));
  r.tool.point = {0.1f + 0.0030f, 0.0010f, -0.001f};  // lower face of the contact cell (below its diagonal)
  r.tick(20);
  ASSERT_EQ(r.app.state(), fw::State::kInContact);
  const int first = r.engine.face();
  r.out.clear();
  r.tool.point = {0.1f + 0.0010f, 0.0030f, -0.001f};  // across the diagonal: the upper face
  r.tick(5);
  const auto ev = r.all<p::ContactEvent>();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, p::ContactKind::kFaceChanged);
  EXPECT_EQ(ev[0].face, r.engine.face());
  EXPECT_NE(r.engine.face(), first);
}

TEST(PatchSession, WholePatchChecksOfTheStoreNameTheElement) {
  // A zero-area face (three collinear home positions) passes the element checks but not the store's publish().
  Rig r;
  r.start();
  p::PatchDownload m = grid_patch(1);
  m.faces[6].n = {m.faces[6].n[0], 9, 10};  // ring nodes 9 and 10 are (-10,-10) and (-5,-10) mm: collinear with
  m.faces[6].n[0] = 11;                     // ring node 11 at (0,-10) mm
  r.send(m);
  const auto faults = r.all<p::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].detail, 6u);
  EXPECT_FALSE(r.engine.pending());
}

TEST(PatchSession, ASecondDownloadBeforeAnyTickSupersedesThePending) {
  // Lock-step boards can receive two patches with no tick between them: the later one runs.
  Rig r;
  r.start();
  r.send(grid_patch(1));
  r.send(grid_patch(2));
  EXPECT_TRUE(r.all<p::Fault>().empty());
  r.tick();
  EXPECT_EQ(r.engine.meta().patch_id, 2u);
  EXPECT_EQ(r.app.state(), fw::State::kReady);
}

TEST(PatchSession, PushFaceSlideAcrossFacesKeepsTheNormalForceContinuous) {
  // hil_tests test_sliding_across_faces_keeps_the_force_continuous[push_face] on the host build: the bench's
  // patch (tools/hapticsim/emulator/patch.py grid_patch(): 10 mm grid, k_s 200, k_d 0.5, home 50 / 0.2, the
  // contact face the lower-right triangle of the centre cell), pressed 3 mm deep at the contact face's centre,
  // then slid +8 / +4 mm in 1 s (10 kHz ticks) across the neighbouring faces. The slide crosses onto face 23,
  // whose third node is a ring node: push face used to move that ring node by K^-1 F (no home spring, almost no
  // stiffness across the sheet), it sank ~0.2 m in ~90 ticks, the face flipped, the tracking hopped between
  // faces and the normal force (normal_n: the engine's, before the output stage's limits) swung between -87 N
  // and +58 N here (the QEMU bench saw -0.54 .. 0.95 N in its force reports).
  Rig r;
  r.app.boot(true);
  // The technique, like every register that shapes the force, is written before arming (as the bench does).
  r.send(p::RegisterWrite{p::Register::kForceReportRate, 1, 1000});
  r.send(p::RegisterWrite{p::Register::kTechnique, 2, static_cast<std::uint32_t>(p::Technique::kPushFace)});
  ASSERT_TRUE(r.app.command(fw::Command::kArm));
  p::PatchDownload m = grid_patch(1, 200.0f, 50.0f, 0.002f, 0.01f, 0.5f, 0.2f);
  m.features = p::feature_bits::kPushFace;
  r.send(m);
  ASSERT_TRUE(r.all<p::Fault>().empty());
  const float cx = 0.1f + 0.01f * 2.0f / 3.0f, cy = 0.01f / 3.0f;  // the contact face's centre
  const float depth = 0.003f;
  r.tool.point = {cx, cy, 0.002f};
  r.tick(10);
  for (int k = 1; k <= 3000; ++k) {  // 0.3 s down to the depth, then a 0.2 s hold
    r.tool.point.z = 0.002f - (0.002f + depth) * static_cast<float>(k) / 3000.0f;
    r.tick();
  }
  r.tick(2000);
  ASSERT_EQ(r.app.state(), fw::State::kInContact);
  r.out.clear();
  std::vector<float> fn;
  int changes = 0;
  for (int k = 1; k <= 11000; ++k) {
    const float s = std::fmin(1.0f, static_cast<float>(k) / 10000.0f);
    r.tool.point.x = cx + 0.008f * s;
    r.tool.point.y = cy + 0.004f * s;
    const fw::TickOutput o = r.tick();
    fn.push_back(o.normal_n);
    if (o.contact_events & fw::kEventFaceChanged) ++changes;
  }
  float mean = 0.0f, lo = fn[0], worst = 0.0f;
  for (std::size_t k = 0; k < fn.size(); ++k) {
    mean += fn[k];
    lo = std::fmin(lo, fn[k]);
    if (k > 0) worst = std::fmax(worst, std::fabs(fn[k] - fn[k - 1]));
  }
  mean /= static_cast<float>(fn.size());
  std::printf("push face slide: %d face changes, mean %.4f N, min %.4f N, largest step %.4f N (%.1f %% of the mean)\n",
              changes, static_cast<double>(mean), static_cast<double>(lo), static_cast<double>(worst),
              static_cast<double>(100.0f * worst / mean));
  EXPECT_GE(changes, 1);
  EXPECT_GT(lo, 0.0f) << "the normal force turned negative while sliding";
  EXPECT_LT(worst, 0.25f * mean);
  EXPECT_EQ(r.app.state(), fw::State::kInContact);
}

// The engine validates its technique parameters when they change (the tick period), not every tick: a period the
// core refuses (zero, NaN) must still give no force, and a valid one afterwards the same force as before.
TEST(PatchSession, InvalidTickPeriodGivesNoForceUntilAValidOne) {
  Rig r;
  const fw::TickOutput pressed = r.press_grid();
  ASSERT_GT(pressed.force.z, 0.0f);
  const hapticsim::core::Vec3<float> before = r.engine.step(r.tool, 1.0e-4f).force;
  ASSERT_GT(before.z, 0.0f);
  for (float bad : {0.0f, -1.0e-4f, std::nanf("")}) {
    const fw::ContactResult c = r.engine.step(r.tool, bad);
    EXPECT_EQ(c.force.x, 0.0f);
    EXPECT_EQ(c.force.y, 0.0f);
    EXPECT_EQ(c.force.z, 0.0f);
    EXPECT_EQ(c.cut_force_n, 0.0f);
  }
  const hapticsim::core::Vec3<float> after = r.engine.step(r.tool, 1.0e-4f).force;
  EXPECT_NEAR(after.z, before.z, 1e-3f * before.z);
}

// A ring_update out of spec (a shift above 12, reserved scale bits, the reserved -128 delta, entries beyond the
// ring capacity) is rejected by the decoder and counted; it moves no ring node and raises no fault, and the next
// good update still applies.
TEST(PatchSession, OutOfSpecRingUpdateIsCountedAndNeverApplied) {
  Rig r;
  r.start();
  r.send(grid_patch(4));
  r.tick();
  const std::array<float, 3> d[2] = {{0, 0, -0.001f}, {0.0005f, 0, 0}};
  const p::RingUpdate u = ring_update(4, 0, d);
  std::array<std::uint8_t, 64> buf{};
  const p::EncodeResult er = p::encode(u, buf);
  ASSERT_EQ(er.error, p::Error::kOk);
  const auto ring_pos = [&] {
    std::array<float, 6> v{};
    for (std::size_t k = 0; k < 2; ++k) {
      const auto& x = r.engine.patch().pos[9 + k];
      v[3 * k] = x.x;
      v[3 * k + 1] = x.y;
      v[3 * k + 2] = x.z;
    }
    return v;
  };
  const std::array<float, 6> before = ring_pos();
  struct Case {
    const char* what;
    std::size_t at;
    std::uint8_t value;
  };
  // ring_update bytes: patch_id, seq, first_node, scale, count, then 3 int8 per node.
  const Case cases[] = {{"shift 13", 3, 13}, {"shift 15", 3, 15}, {"saturated shift 15", 3, 0x8F},
                        {"reserved scale bit", 3, 0x12}, {"-128 delta", 7, 0x80},
                        {"beyond the ring capacity", 2, static_cast<std::uint8_t>(p::kMaxPatchRing - 1)}};
  std::uint32_t n = 0;
  for (const Case& c : cases) {
    p::Frame f{p::RingUpdate::kId, static_cast<std::uint8_t>(p::fd_round_up(er.size)), true, {}};
    std::copy(buf.begin(), buf.begin() + er.size, f.data.begin());
    f.data[c.at] = c.value;
    const std::uint32_t errors = r.ep.counters().rx_errors;
    r.ep.on_frame(f, Rig::sink, &r);
    ++n;
    EXPECT_EQ(r.ep.counters().rx_errors, errors + 1) << c.what;
    EXPECT_EQ(r.ep.counters().rx_out_of_spec, n) << c.what;
    EXPECT_EQ(ring_pos(), before) << c.what;
    EXPECT_EQ(r.app.state(), fw::State::kReady) << c.what;
  }
  // The heartbeat carries the count.
  r.out.clear();
  r.tick(2000);
  const auto hb = r.all<p::HeartbeatBoard>();
  ASSERT_FALSE(hb.empty());
  EXPECT_EQ(hb.back().rx_errors, r.ep.counters().rx_errors);
  r.send(u);
  EXPECT_NEAR(r.engine.patch().pos[9].z, before[2] - 0.001f, 1e-5f);
}

// In contact, an out-of-spec ring_update (shift 13 and 15 on deltas that would move the ring by tens of metres,
// the reserved -128 delta) changes nothing the hand feels: the board pressed the same way without it commands
// the same force, tick for tick, and reports the same normal force; only the rejection counters move.
TEST(PatchSession, OutOfSpecRingUpdateInContactLeavesTheForceUnchanged) {
  Rig with, without;
  const fw::TickOutput pressed = with.press_grid();
  (void)without.press_grid();
  ASSERT_EQ(pressed.state, fw::State::kInContact);
  ASSERT_GT(pressed.force.z, 0.05f);
  // Every ring entry of the grid pushed 1 mm down by the good update; the bad ones rewrite its scale or a delta.
  std::array<std::array<float, 3>, 16> d{};
  for (auto& v : d) v = {0.0f, 0.0f, -0.001f};
  const p::RingUpdate u = ring_update(3, 0, d);
  std::array<std::uint8_t, 64> buf{};
  const p::EncodeResult er = p::encode(u, buf);
  ASSERT_EQ(er.error, p::Error::kOk);
  struct Case {
    const char* what;
    std::size_t at;
    std::uint8_t value;
  };
  // ring_update bytes: patch_id, seq, first_node, scale, count, then 3 int8 per node.
  const Case cases[] = {{"shift 13", 3, 13}, {"shift 15", 3, 15}, {"-128 delta", 5 + 3 * 4 + 2, 0x80}};
  const std::uint32_t errors = with.ep.counters().rx_errors;
  for (const Case& c : cases) {
    p::Frame f{p::RingUpdate::kId, static_cast<std::uint8_t>(p::fd_round_up(er.size)), true, {}};
    std::copy(buf.begin(), buf.begin() + er.size, f.data.begin());
    f.data[c.at] = c.value;
    with.ep.on_frame(f, Rig::sink, &with);
    for (int k = 0; k < 50; ++k) {
      const fw::TickOutput a = with.tick();
      const fw::TickOutput b = without.tick();
      ASSERT_EQ(a.force.x, b.force.x) << c.what << " tick " << k;
      ASSERT_EQ(a.force.y, b.force.y) << c.what << " tick " << k;
      ASSERT_EQ(a.force.z, b.force.z) << c.what << " tick " << k;
      ASSERT_EQ(a.normal_n, b.normal_n) << c.what << " tick " << k;
      ASSERT_EQ(a.state, fw::State::kInContact) << c.what;
    }
  }
  EXPECT_EQ(with.ep.counters().rx_errors, errors + 3);
  EXPECT_EQ(with.ep.counters().rx_out_of_spec, 3u);
  EXPECT_EQ(without.ep.counters().rx_out_of_spec, 0u);
  EXPECT_EQ(with.app.fault_flags(), 0u);
}

// force_report: force and normal are what the safety stage commands to the motors, requested and
// requested_normal what the technique asked for. Clamped by the force limit, the report's force is the clamped
// one (its normal with it) while the request beside it is the technique's, the same as on a board without the
// limit.
TEST(PatchSession, ForceReportUnderTheForceLimitCarriesTheClampedForceAndTheRequest) {
  Rig free_board;
  const fw::TickOutput unclamped = free_board.press_grid();
  ASSERT_EQ(unclamped.state, fw::State::kInContact);
  const float limit = 0.5f * unclamped.force.z;
  Rig r;
  r.app.boot(true);
  r.send(p::RegisterWrite{p::Register::kForceLimit, 2, std::bit_cast<std::uint32_t>(limit)});
  ASSERT_NEAR(r.app.registers().f32<p::Register::kForceLimit>(), limit, 0.0f);
  const fw::TickOutput o = r.press_grid();  // start() arms again: ok when armed
  ASSERT_EQ(o.state, fw::State::kInContact);
  ASSERT_NEAR(o.force.z, limit, 1e-5f);
  const auto reports = r.all<p::ForceReport>();
  ASSERT_FALSE(reports.empty());
  const p::ForceReport& fr = reports.back();
  EXPECT_NEAR(fr.force[2], limit, 1e-3f);
  EXPECT_NEAR(fr.normal, limit, 1e-3f);  // the normal rendering: the force lies along the face normal
  EXPECT_NEAR(fr.requested[2], unclamped.force.z, 1e-3f);
  EXPECT_NEAR(fr.requested_normal, unclamped.normal_n, 1e-3f);
  EXPECT_GT(fr.requested_normal, fr.normal + 0.4f * unclamped.normal_n);
  EXPECT_EQ(fr.flags & p::tool_flags::kSaturated, 0u);  // a clamp is not a fixed-point bound
}

// In timeout (the host fell silent) the output ramps to zero and stays off: the report says zero force and zero
// normal force while the technique, still pressed, keeps requesting its force beside it.
TEST(PatchSession, ForceReportInTimeoutCarriesZeroAndTheRequest) {
  Rig r;
  const fw::TickOutput pressed = r.press_grid();
  ASSERT_GT(pressed.normal_n, 0.05f);
  fw::TickOutput o{};
  for (int k = 0; k < 4000 && o.state != fw::State::kTimeout; ++k) {  // no host traffic: the watchdog expires
    o = r.app.tick(r.tool);
    r.ep.on_tick(o, r.tool, Rig::sink, &r);
  }
  ASSERT_EQ(o.state, fw::State::kTimeout);
  r.out.clear();
  for (int k = 0; k < 500; ++k) {  // past the watchdog ramp
    o = r.app.tick(r.tool);
    r.ep.on_tick(o, r.tool, Rig::sink, &r);
  }
  ASSERT_EQ(o.state, fw::State::kTimeout);
  const auto reports = r.all<p::ForceReport>();
  ASSERT_FALSE(reports.empty());
  const p::ForceReport& fr = reports.back();
  EXPECT_EQ(fr.force, (std::array<float, 3>{0.0f, 0.0f, 0.0f}));
  EXPECT_EQ(fr.normal, 0.0f);
  EXPECT_NEAR(fr.requested_normal, pressed.normal_n, 0.02f * pressed.normal_n);
  EXPECT_NEAR(fr.requested[2], pressed.force.z, 0.02f * pressed.force.z);
}

namespace {

// The sheet pressed `depth` into its middle with the patch's spring law and return half-springs; the force and the
// pressed node's depth after the press has settled.
struct Pressed {
  float force = 0.0f;
  float lowest = 0.0f;  // the deepest board node (m, < 0)
};
Pressed press_with(float depth, float spring_power, float return_scale, float ks = 200.0f) {
  Rig r;
  p::PatchDownload m = grid_patch(4, ks);
  m.spring_power = spring_power;
  m.return_scale = return_scale;
  r.start();
  r.send(m);
  r.tool.point.z = -depth;
  const fw::TickOutput o = r.tick(400);
  EXPECT_EQ(o.state, fw::State::kInContact);
  Pressed out;
  out.force = o.force.z;
  for (int i = 0; i < 9; ++i) out.lowest = std::fmin(out.lowest, r.engine.displacement(i).z);
  return out;
}

}  // namespace

// [0130] second bullet: a patch that carries a spring exponent pulls with k_s |e|^p. Doubling the press stiffens the
// sheet under either law (its springs turn toward the press), and more under the square law, whose springs and home
// springs stiffen with their extension.
TEST(PatchSession, ThePowerLawChangesTheForceCurve) {
  const float hooke = press_with(0.004f, 0.0f, 0.0f).force / press_with(0.002f, 0.0f, 0.0f).force;
  // ks in N/m^2: about the Hooke sheet's force at a 2 mm extension.
  const float square = press_with(0.004f, 2.0f, 0.0f, 1e5f).force / press_with(0.002f, 2.0f, 0.0f, 1e5f).force;
  EXPECT_GT(hooke, 1.5f);
  EXPECT_GT(square, 1.3f * hooke) << "Hooke " << hooke << ", square law " << square;
  // Out of its range, the exponent refuses the patch.
  Rig r;
  r.start();
  r.out.clear();
  p::PatchDownload bad = grid_patch(5);
  bad.spring_power = 0.5f;
  r.send(bad);
  const auto faults = r.all<p::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_NE(faults[0].raised & p::fault_bits::kPatchInvalid, 0u);
  EXPECT_FALSE(r.engine.has_patch());
}

// Claims 10-12, 40-44: with return half-springs the force on the hand comes from them (and the home spring), the
// deformation from the forward springs: twice the return constants give a larger force for the same deformation.
TEST(PatchSession, ReturnHalfSpringsChangeTheFeedbackAndNotTheDeformation) {
  const Pressed net = press_with(0.002f, 0.0f, 0.0f);
  const Pressed same = press_with(0.002f, 0.0f, 1.0f);
  const Pressed twice = press_with(0.002f, 0.0f, 2.0f);
  EXPECT_NEAR(same.force, net.force, 1e-3f * net.force);  // return halves equal to the forward springs: no change
  EXPECT_GT(twice.force, 1.5f * net.force);
  EXPECT_NEAR(twice.lowest, net.lowest, 1e-6f);  // the same deformation
}
