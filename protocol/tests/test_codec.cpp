// Message payload codec: randomised round trips of every message, and every way a payload can be malformed.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cstdint>
#include <limits>
#include <random>
#include <tuple>
#include <vector>

#include "protocol/spec_messages.hpp"
#include "protocol/spec_registers.hpp"
#include "protocol/spec_testing.hpp"

namespace hp = hapticsim::protocol;

namespace {

template <typename Msg>
std::vector<std::uint8_t> encode_vec(const Msg& m) {
  std::vector<std::uint8_t> buf(Msg::kMaxSize);
  const hp::EncodeResult r = hp::encode(m, buf);
  EXPECT_EQ(r.error, hp::Error::kOk) << Msg::kName;
  buf.resize(r.size);
  return buf;
}

template <typename Msg>
void round_trip_random(std::mt19937& rng, int iterations) {
  for (int it = 0; it < iterations; ++it) {
    Msg m{};
    hp::testing::randomize(m, rng);
    std::vector<std::uint8_t> buf(Msg::kMaxSize);
    const hp::EncodeResult r = hp::encode(m, buf);
    ASSERT_EQ(r.error, hp::Error::kOk) << Msg::kName << " iteration " << it;
    ASSERT_FALSE(r.saturated) << Msg::kName;
    ASSERT_GE(r.size, Msg::kMinSize);
    ASSERT_LE(r.size, Msg::kMaxSize);
    buf.resize(r.size);
    Msg back{};
    ASSERT_EQ(hp::decode(buf, back), hp::Error::kOk) << Msg::kName << " iteration " << it;
    ASSERT_TRUE(back == m) << Msg::kName << " iteration " << it;
    ASSERT_EQ(encode_vec(back), buf) << Msg::kName;
    // Every strict prefix is an error, never a crash or a silent partial message.
    for (std::size_t n = 0; n < buf.size(); n += 1 + buf.size() / 16) {
      Msg part{};
      ASSERT_NE(hp::decode(std::span<const std::uint8_t>(buf.data(), n), part), hp::Error::kOk)
          << Msg::kName << " prefix " << n;
    }
    // Zero padding to the CAN FD length is accepted, non-zero padding is not.
    if (buf.size() <= 64 && hp::fd_round_up(buf.size()) > buf.size()) {
      std::vector<std::uint8_t> padded = buf;
      padded.resize(hp::fd_round_up(buf.size()), 0);
      Msg p{};
      ASSERT_EQ(hp::decode(padded, p), hp::Error::kOk) << Msg::kName;
      padded.back() = 0x5A;
      ASSERT_EQ(hp::decode(padded, p), hp::Error::kBadLength) << Msg::kName;
    }
    std::vector<std::uint8_t> longer = buf;
    longer.resize(buf.size() + 80, 0);
    Msg l{};
    ASSERT_EQ(hp::decode(longer, l), hp::Error::kBadLength) << Msg::kName;
  }
}

}  // namespace

TEST(Codec, RandomRoundTripOfEveryMessage) {
  std::mt19937 rng(12345);
  std::apply([&](auto... tag) { (round_trip_random<decltype(tag)>(rng, decltype(tag)::kMultiFrame ? 150 : 1500), ...); },
             hp::testing::AllMessages{});
}

TEST(Codec, UndefinedEnumValueIsRejected) {
  hp::HeartbeatBoard hb{};
  hb.state = hp::BoardState::kReady;
  std::vector<std::uint8_t> buf = encode_vec(hb);
  buf[0] = 99;
  hp::HeartbeatBoard back{};
  EXPECT_EQ(hp::decode(buf, back), hp::Error::kBadEnum);
  // A closed enum inside a message with open ids is still checked.
  hp::CommandReply cr{};
  std::vector<std::uint8_t> b2 = encode_vec(cr);
  b2[2] = 6;  // status: command_status has 0..5
  EXPECT_EQ(hp::decode(b2, cr), hp::Error::kBadEnum);
}

// Register ids and command ops are plain u8 on the wire: every value decodes, so the board can answer
// unknown_register / unknown_command instead of dropping the request as a decode error.
TEST(Codec, UnknownRegisterIdAndCommandOpDecodeAndEchoIntact) {
  for (unsigned id = 0; id < 256; ++id) {
    hp::RegisterRead rr{static_cast<hp::Register>(id), 9};
    std::vector<std::uint8_t> buf = encode_vec(rr);
    ASSERT_EQ(buf[0], id);
    hp::RegisterRead back{};
    ASSERT_EQ(hp::decode(buf, back), hp::Error::kOk) << id;
    EXPECT_EQ(static_cast<unsigned>(back.reg), id);
    EXPECT_EQ(hp::find_register(back.reg) == nullptr, !hp::is_valid_register(static_cast<std::uint8_t>(id))) << id;
    hp::RegisterReply rep{back.reg, back.seq, hp::RegisterStatus::kUnknownRegister, 0};
    hp::RegisterReply rep_back{};
    ASSERT_EQ(hp::decode(encode_vec(rep), rep_back), hp::Error::kOk);
    EXPECT_EQ(rep_back, rep);
    hp::Command c{static_cast<hp::CommandOp>(id), 3, 0xFFFFFFFFu};
    hp::Command c_back{};
    ASSERT_EQ(hp::decode(encode_vec(c), c_back), hp::Error::kOk);
    EXPECT_EQ(c_back, c);
  }
}

TEST(Codec, PatchNodeCarriesItsHomeSpring) {
  hp::PatchDownload pd{};
  pd.node_count = static_cast<std::uint8_t>(hp::kMaxPatchNodes);
  for (std::size_t i = 0; i < pd.node_count; ++i) {
    pd.nodes[i].mass = 0.002f;
    pd.nodes[i].home_k_s = 25.0f + static_cast<float>(i);
    pd.nodes[i].home_k_d = 0.125f * static_cast<float>(i);
  }
  std::vector<std::uint8_t> buf = encode_vec(pd);
  hp::PatchDownload back{};
  ASSERT_EQ(hp::decode(buf, back), hp::Error::kOk);
  EXPECT_EQ(back.nodes[31].home_k_s, 56.0f);
  EXPECT_EQ(back.nodes[31].home_k_d, 3.875f);
  // A home spring constant is a float like the edge springs': NaN is refused, not sent.
  pd.nodes[5].home_k_s = std::numeric_limits<float>::quiet_NaN();
  std::array<std::uint8_t, hp::PatchDownload::kMaxSize> out{};
  EXPECT_EQ(hp::encode(pd, out).error, hp::Error::kNonFinite);
}

TEST(Codec, UndefinedFlagBitsAreRejected) {
  hp::HeartbeatBoard hb{};
  hb.faults = static_cast<std::uint16_t>(1u << 15);
  std::array<std::uint8_t, 16> buf{};
  EXPECT_EQ(hp::encode(hb, buf).error, hp::Error::kBadFlags);
  hb.faults = hp::fault_bits::kWatchdogExpired;
  std::vector<std::uint8_t> ok = encode_vec(hb);
  ok[3] = 0x80;  // bit 15 of faults
  EXPECT_EQ(hp::decode(ok, hb), hp::Error::kBadFlags);
}

TEST(Codec, CountAboveCapacityIsRejected) {
  hp::PatchState ps{};
  ps.count = 20;
  std::array<std::uint8_t, 128> buf{};
  EXPECT_EQ(hp::encode(ps, buf).error, hp::Error::kBadCount);
  ps.count = 0;
  std::vector<std::uint8_t> b = encode_vec(ps);
  b[6] = 20;
  b.resize(64, 0);
  EXPECT_EQ(hp::decode(b, ps), hp::Error::kBadCount);
}

TEST(Codec, NonFiniteFloatFieldsAreRejected) {
  hp::PatchDownload pd{};
  pd.origin = {0.0f, std::numeric_limits<float>::quiet_NaN(), 0.0f};
  std::vector<std::uint8_t> buf(hp::PatchDownload::kMaxSize);
  EXPECT_EQ(hp::encode(pd, buf).error, hp::Error::kNonFinite);
  pd.origin = {0.0f, 0.0f, 0.0f};
  pd.node_count = 1;
  pd.nodes[0].mass = std::numeric_limits<float>::infinity();
  EXPECT_EQ(hp::encode(pd, buf).error, hp::Error::kNonFinite);
  pd.nodes[0].mass = 0.01f;
  std::vector<std::uint8_t> ok = encode_vec(pd);
  // origin[0] starts after patch_id (1), features (2), material (1).
  ok[4] = 0x00;
  ok[5] = 0x00;
  ok[6] = 0xC0;
  ok[7] = 0x7F;  // quiet NaN
  EXPECT_EQ(hp::decode(ok, pd), hp::Error::kNonFinite);
}

TEST(Codec, SaturationClampsAndSetsTheFlag) {
  hp::ToolState ts{};
  ts.point = {1.0f, -0.01f, 0.0f};  // 1 m is beyond the +-0.327 m range
  ts.axis = {0.0f, 0.0f, 1.0f};     // exactly representable: must not flag
  std::vector<std::uint8_t> buf(hp::ToolState::kMaxSize);
  const hp::EncodeResult r = hp::encode(ts, buf);
  EXPECT_EQ(r.error, hp::Error::kOk);
  EXPECT_TRUE(r.saturated);
  hp::ToolState back{};
  ASSERT_EQ(hp::decode(buf, back), hp::Error::kOk);
  EXPECT_NE(back.flags & hp::tool_flags::kSaturated, 0);
  EXPECT_NEAR(back.point[0], 0.32767f, 1e-6f);
  EXPECT_NEAR(back.point[1], -0.01f, 1e-6f);
  EXPECT_NEAR(back.axis[2], 1.0f, 1e-6f);

  ts.point = {0.1f, 0.0f, 0.0f};
  const hp::EncodeResult r2 = hp::encode(ts, buf);
  EXPECT_FALSE(r2.saturated);
  ASSERT_EQ(hp::decode(buf, back), hp::Error::kOk);
  EXPECT_EQ(back.flags & hp::tool_flags::kSaturated, 0);

  hp::ForceReport fr{};
  fr.force = {std::numeric_limits<float>::quiet_NaN(), 0.0f, 100.0f};  // NaN never reaches the wire
  const hp::EncodeResult r3 = hp::encode(fr, buf);
  EXPECT_TRUE(r3.saturated);
  hp::ForceReport fb{};
  ASSERT_EQ(hp::decode(std::span<const std::uint8_t>(buf.data(), r3.size), fb), hp::Error::kOk);
  EXPECT_EQ(fb.force[0], 0.0f);
  EXPECT_NEAR(fb.force[2], 32.767f, 1e-4f);
}

TEST(Codec, PatchWithoutCuttingCarriesNoCutFields) {
  hp::PatchDownload pd{};
  pd.cut_threshold = 2.5f;
  pd.friction = 0.3f;
  pd.cut_hysteresis = 20;
  pd.cut_give = 50;
  const std::size_t plain = encode_vec(pd).size();
  pd.features = hp::feature_bits::kCutting;
  const std::vector<std::uint8_t> cut = encode_vec(pd);
  EXPECT_EQ(cut.size(), plain + 4);  // threshold u16, hysteresis and give u8
  pd.features = static_cast<std::uint16_t>(hp::feature_bits::kCutting | hp::feature_bits::kFriction);
  EXPECT_EQ(encode_vec(pd).size(), plain + 6);
  hp::PatchDownload back{};
  ASSERT_EQ(hp::decode(cut, back), hp::Error::kOk);
  EXPECT_NEAR(back.cut_threshold, 2.5f, 1e-3f);
  EXPECT_EQ(back.cut_hysteresis, 20u);
  EXPECT_EQ(back.cut_give, 50u);
  EXPECT_EQ(back.friction, 0.0f);  // not on the wire without the friction feature
}

TEST(Codec, ShortOutputBufferIsAnError) {
  hp::ToolState ts{};
  std::array<std::uint8_t, 10> small{};
  EXPECT_EQ(hp::encode(ts, small).error, hp::Error::kBufferTooSmall);
}

TEST(Codec, DecodeAnyDispatchesById) {
  hp::ContactEvent ce{};
  ce.kind = hp::ContactKind::kFaceChanged;
  ce.face = 7;
  const std::vector<std::uint8_t> buf = encode_vec(ce);
  int calls = 0;
  EXPECT_EQ(hp::decode_any(hp::ContactEvent::kId, buf,
                           [&](const auto& msg) {
                             if constexpr (std::is_same_v<std::decay_t<decltype(msg)>, hp::ContactEvent>) {
                               EXPECT_EQ(msg.face, 7);
                               EXPECT_EQ(msg.kind, hp::ContactKind::kFaceChanged);
                               ++calls;
                             }
                           }),
            hp::Error::kOk);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(hp::decode_any(0x7FF, buf, [](const auto&) {}), hp::Error::kUnknownId);
  EXPECT_EQ(hp::message_name(hp::ContactEvent::kId), std::string_view("contact_event"));
}

TEST(Codec, IdentifiersAreOrderedByUrgency) {
  // Lower identifiers win arbitration: faults, then heartbeats, then force, then the streams.
  EXPECT_LT(hp::Fault::kId, hp::HeartbeatBoard::kId);
  EXPECT_LT(hp::HeartbeatHost::kId, hp::ForceReport::kId);
  EXPECT_LT(hp::ForceReport::kId, hp::ToolState::kId);
  EXPECT_LT(hp::ToolState::kId, hp::PatchDownload::kId);
  EXPECT_LT(hp::PatchDownload::kId, hp::RegisterWrite::kId);
  for (std::uint16_t id : hp::kMessageIds) EXPECT_LT(id, 0x800);
}

TEST(Codec, RegisterTableIsConsistent) {
  for (const hp::RegisterInfo& r : hp::kRegisters) {
    EXPECT_TRUE(hp::is_valid_register(static_cast<std::uint8_t>(r.id))) << r.name;
    EXPECT_LE(r.min, r.default_value) << r.name;
    EXPECT_LE(r.default_value, r.max) << r.name;
    EXPECT_EQ(hp::find_register(r.id), &r);
    EXPECT_EQ(r.writable, r.writable_states != 0) << r.name;
    EXPECT_EQ(r.writable_states & ~0x3Fu, 0u) << r.name;  // board_state bits only
    EXPECT_EQ(r.feature & ~hp::feature_bits::kAll, 0u) << r.name;
    if (r.type == hp::RegisterType::kU32) {
      EXPECT_EQ(static_cast<double>(r.min_raw), r.min) << r.name;
      EXPECT_EQ(static_cast<double>(r.max_raw), r.max) << r.name;
      EXPECT_EQ(static_cast<double>(r.default_raw), r.default_value) << r.name;
    } else {
      EXPECT_EQ(std::bit_cast<float>(r.min_raw), static_cast<float>(r.min)) << r.name;
      EXPECT_EQ(std::bit_cast<float>(r.max_raw), static_cast<float>(r.max)) << r.name;
      EXPECT_EQ(std::bit_cast<float>(r.default_raw), static_cast<float>(r.default_value)) << r.name;
    }
  }
  EXPECT_EQ(hp::find_register(static_cast<hp::Register>(0xEE)), nullptr);
  EXPECT_EQ(hp::register_index(static_cast<hp::Register>(0xEE)), hp::kRegisters.size());
}

// The generated transition table is closed: every pair is a transition or rejected with the state unchanged, and
// only the listed pairs lead into a driving state.
TEST(Codec, BoardTransitionTableIsClosed) {
  int into_driving = 0;
  for (std::size_t s = 0; s < hp::kBoardStateCount; ++s) {
    for (std::size_t e = 0; e < hp::kBoardEventCount; ++e) {
      bool ok = false;
      const auto from = static_cast<hp::BoardState>(s);
      const hp::BoardState to = hp::next_state(from, static_cast<hp::BoardEvent>(e), &ok);
      if (!ok) {
        EXPECT_EQ(to, from);
      }
      if (ok && hp::drives_outputs(to) && !hp::drives_outputs(from)) ++into_driving;
    }
  }
  EXPECT_EQ(into_driving, 2);  // idle --arm--> ready and timeout --arm--> ready
  bool ok = true;
  EXPECT_EQ(hp::next_state(hp::BoardState::kFault, hp::BoardEvent::kArm, &ok), hp::BoardState::kFault);
  EXPECT_FALSE(ok);
  EXPECT_EQ(hp::next_state(static_cast<hp::BoardState>(9), hp::BoardEvent::kArm, &ok), static_cast<hp::BoardState>(9));
  EXPECT_FALSE(ok);
  for (const hp::CommandInfo& c : hp::kCommands) EXPECT_EQ(hp::find_command(c.op), &c);
  EXPECT_EQ(hp::find_command(static_cast<hp::CommandOp>(0xEE)), nullptr);
}

TEST(Codec, StreamsFitOneCanFdFrame) {
  EXPECT_LE(hp::PatchState::kMaxSize, 64u);
  EXPECT_LE(hp::RingUpdate::kMaxSize, 64u);
  EXPECT_LE(hp::ToolState::kMaxSize, 64u);
  EXPECT_GE(hp::kMaxPatchNodes, 32u);
  EXPECT_GE(hp::kMaxPatchSprings, 128u);
}

// Values the spec's `valid` rules exclude: a node-stream shift above 12, the reserved bits 4-6 of `scale`, the
// reserved -128 delta, slices beyond the indices they address, a tool beyond 1, face indices beyond the capacity.
// The decoder rejects each with out_of_range and the encoder refuses to send it.
TEST(Codec, OutOfSpecValuesAreRejectedBothWays) {
  hp::RingUpdate ring{};
  ring.patch_id = 1;
  ring.first_node = 0;
  ring.count = 2;
  ring.scale = 3;
  ring.nodes[0].d = {10, -20, 30};
  ring.nodes[1].d = {-127, 127, 0};
  std::array<std::uint8_t, 64> good{};
  const hp::EncodeResult enc = hp::encode(ring, good);
  ASSERT_EQ(enc.error, hp::Error::kOk);
  // The encoded ring_update with byte `at` replaced by `value`, decoded.
  const auto decode_with = [&](std::size_t at, std::uint8_t value) {
    std::array<std::uint8_t, 64> b = good;
    b[at] = value;
    hp::RingUpdate back{};
    return hp::decode(std::span<const std::uint8_t>(b.data(), enc.size), back);
  };
  constexpr std::size_t kFirst = 2, kScale = 3, kDelta0 = 5;  // byte offsets in ring_update
  for (std::uint8_t scale : {std::uint8_t{13}, std::uint8_t{14}, std::uint8_t{15}, std::uint8_t{0x8D},
                             std::uint8_t{0x10}, std::uint8_t{0x40}}) {
    EXPECT_EQ(decode_with(kScale, scale), hp::Error::kOutOfRange) << "scale " << int{scale};
    hp::RingUpdate m = ring;
    m.scale = scale;
    std::array<std::uint8_t, 64> out{};
    EXPECT_EQ(hp::encode(m, out).error, hp::Error::kOutOfRange) << "scale " << int{scale};
  }
  for (std::uint8_t scale : {std::uint8_t{0}, std::uint8_t{12}, std::uint8_t{0x8C}}) {
    EXPECT_EQ(decode_with(kScale, scale), hp::Error::kOk) << "scale " << int{scale};
  }
  for (std::size_t c = 0; c < 6; ++c) {
    EXPECT_EQ(decode_with(kDelta0 + c, 0x80), hp::Error::kOutOfRange) << "component " << c;  // -128
  }
  {
    hp::RingUpdate m = ring;
    m.nodes[1].d[2] = -128;
    std::array<std::uint8_t, 64> out{};
    EXPECT_EQ(hp::encode(m, out).error, hp::Error::kOutOfRange);
  }
  // Two entries from the last ring index run past the ring capacity; the last two fit.
  EXPECT_EQ(decode_with(kFirst, static_cast<std::uint8_t>(hp::kMaxPatchRing - 1)), hp::Error::kOutOfRange);
  EXPECT_EQ(decode_with(kFirst, static_cast<std::uint8_t>(hp::kMaxPatchRing - 2)), hp::Error::kOk);
  {
    hp::PatchState ps{};
    ps.first_node = static_cast<std::uint8_t>(hp::kMaxPatchNodes);
    ps.count = 1;
    std::array<std::uint8_t, 64> out{};
    EXPECT_EQ(hp::encode(ps, out).error, hp::Error::kOutOfRange);
    ps.first_node = 0;
    ps.scale = 13;
    EXPECT_EQ(hp::encode(ps, out).error, hp::Error::kOutOfRange);
  }
  {
    hp::ToolState ts{};
    ts.tool = 2;
    std::array<std::uint8_t, 64> out{};
    EXPECT_EQ(hp::encode(ts, out).error, hp::Error::kOutOfRange);
    ts.tool = 1;
    const hp::EncodeResult r = hp::encode(ts, out);
    ASSERT_EQ(r.error, hp::Error::kOk);
    out[0] = 2;
    hp::ToolState t2{};
    EXPECT_EQ(hp::decode(std::span<const std::uint8_t>(out.data(), r.size), t2), hp::Error::kOutOfRange);
  }
  {
    const hp::ContactEvent ce{hp::ContactKind::kContactMade, 0, 1, 255, 7};  // 255: no face
    std::array<std::uint8_t, 64> out{};
    const hp::EncodeResult r = hp::encode(ce, out);
    ASSERT_EQ(r.error, hp::Error::kOk);
    hp::ContactEvent c2{};
    EXPECT_EQ(hp::decode(std::span<const std::uint8_t>(out.data(), r.size), c2), hp::Error::kOk);
    out[3] = static_cast<std::uint8_t>(hp::kMaxPatchFaces);
    EXPECT_EQ(hp::decode(std::span<const std::uint8_t>(out.data(), r.size), c2), hp::Error::kOutOfRange);
  }
}

// A patch whose spring or face names a node beyond every capacity, or whose contact face is beyond the face
// capacity, is out of spec as a whole.
TEST(Codec, PatchIndicesBeyondTheCapacitiesAreRejected) {
  hp::PatchDownload pd{};
  pd.node_count = 3;
  pd.face_count = 1;
  pd.spring_count = 1;
  for (auto& n : pd.nodes) n.mass = 0.01f;
  pd.faces[0].n = {0, 1, 2};
  pd.springs[0].a = 0;
  pd.springs[0].b = 1;
  std::vector<std::uint8_t> buf(hp::PatchDownload::kMaxSize);
  ASSERT_EQ(hp::encode(pd, buf).error, hp::Error::kOk);
  hp::PatchDownload bad = pd;
  bad.springs[0].b = static_cast<std::uint8_t>(hp::kMaxPatchNodes + hp::kMaxPatchRing);
  EXPECT_EQ(hp::encode(bad, buf).error, hp::Error::kOutOfRange);
  bad = pd;
  bad.faces[0].n[1] = static_cast<std::uint8_t>(hp::kMaxPatchNodes + hp::kMaxPatchRing);
  EXPECT_EQ(hp::encode(bad, buf).error, hp::Error::kOutOfRange);
  bad = pd;
  bad.contact_face = static_cast<std::uint8_t>(hp::kMaxPatchFaces);
  EXPECT_EQ(hp::encode(bad, buf).error, hp::Error::kOutOfRange);
  // The same on decode: patch the encoded bytes (spring b sits after the fixed header and the three nodes).
  const hp::EncodeResult r = hp::encode(pd, buf);
  ASSERT_EQ(r.error, hp::Error::kOk);
  const std::size_t spring_b = hp::PatchDownload::kMinSize + 3 * hp::PatchNode::kSize + 1;
  ASSERT_EQ(buf.at(spring_b), 1);
  buf.at(spring_b) = 200;
  hp::PatchDownload back{};
  EXPECT_EQ(hp::decode(std::span<const std::uint8_t>(buf.data(), r.size), back), hp::Error::kOutOfRange);
}
