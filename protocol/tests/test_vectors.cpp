// The shared test vectors (protocol/vectors/vectors.toml, written with the Python codec): the C++ codec must
// decode every vector's frames to its fields, and encode the decoded message back to the same frames.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <sstream>
#include <string>
#include <toml++/toml.h>
#include <vector>

#include "protocol/reassembler.hpp"
#include "protocol/transport.hpp"

namespace hp = hapticsim::protocol;

namespace {

struct VectorFrame {
  std::uint16_t id;
  std::vector<std::uint8_t> data;
};

std::vector<VectorFrame> parse_frames(const toml::array& arr, const std::string& name) {
  std::vector<VectorFrame> out;
  for (const auto& node : arr) {
    const std::string s = node.value_or(std::string{});
    const auto hash = s.find('#');
    EXPECT_NE(hash, std::string::npos) << name << ": frame '" << s << "' expected ID#HEX";
    if (hash == std::string::npos) continue;
    VectorFrame f{static_cast<std::uint16_t>(std::stoul(s.substr(0, hash), nullptr, 16)), {}};
    const std::string hex = s.substr(hash + 1);
    for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
      f.data.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
    }
    out.push_back(std::move(f));
  }
  return out;
}

std::string key_of(const hp::FieldRef& r) {
  // ostringstream rather than operator+: GCC 12 at -O3 reports a false -Wrestrict on string concatenation.
  std::ostringstream k;
  if (!r.array.empty()) k << r.array << '[' << r.element << "].";
  k << r.name;
  if (r.component >= 0) k << '[' << r.component << ']';
  return k.str();
}

// The vector file, parsed once per test; a parse error fails the test with the file's message.
toml::table load_vectors() {
  try {
    return toml::parse_file(HAPTICSIM_PROTOCOL_VECTORS);
  } catch (const toml::parse_error& e) {
    ADD_FAILURE() << HAPTICSIM_PROTOCOL_VECTORS << ": " << e.description();
    return {};
  }
}

// The frames of one table fed to a fresh reassembler: each must be accepted and only the last complete the
// message, which must be the table's `message`; then on_message(completed transfer, frames) while both live.
template <typename Fn>
void reassemble(const toml::table& v, const std::string& name, hp::Profile profile, Fn&& on_message) {
  const std::vector<VectorFrame> frames = parse_frames(*v["frames"].as_array(), name);
  ASSERT_FALSE(frames.empty()) << name;
  hp::Reassembler<1, hp::PatchDownload::kMaxSize> rx(profile, 1000000);
  hp::FeedResult done{};
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const hp::FeedResult r = rx.feed(frames[i].id, frames[i].data, 0);
    ASSERT_EQ(r.error, hp::Error::kOk) << name << " frame " << i << ": " << hp::error_name(r.error);
    ASSERT_EQ(r.complete, i + 1 == frames.size()) << name << " frame " << i;
    done = r;
  }
  ASSERT_STREQ(hp::message_name(done.id), v["message"].value_or(std::string{}).c_str()) << name;
  on_message(done, frames);
}

}  // namespace

TEST(Vectors, CppCodecAgreesWithTheSharedVectors) {
  const toml::table doc = load_vectors();
  const toml::array* vectors = doc["vector"].as_array();
  ASSERT_NE(vectors, nullptr) << "no [[vector]] tables";
  ASSERT_GE(vectors->size(), 20u);
  for (const auto& vnode : *vectors) {
    const toml::table& v = *vnode.as_table();
    const std::string name = v["name"].value_or(std::string{"?"});
    const std::string profile_name = v["profile"].value_or(std::string{});
    ASSERT_TRUE(profile_name == "fd" || profile_name == "classic") << name << ": profile '" << profile_name << "'";
    const hp::Profile profile = profile_name == "fd" ? hp::Profile::kFd : hp::Profile::kClassic;
    const auto tid = static_cast<std::uint8_t>(v["transfer_id"].value_or(0));
    reassemble(v, name, profile, [&](const hp::FeedResult& done, const std::vector<VectorFrame>& frames) {
      std::map<std::string, double> want;
      for (const auto& [k, val] : *v["fields"].as_table()) {
        want[std::string(k.str())] = val.is_integer() ? static_cast<double>(val.as_integer()->get()) : val.value_or(0.0);
      }
      const hp::Error e = hp::decode_any(done.id, done.payload, [&](const auto& msg) {
        std::map<std::string, double> got;
        hp::for_each_field(msg, [&](const hp::FieldRef& ref, double value) { got[key_of(ref)] = value; });
        ASSERT_EQ(got.size(), want.size()) << name;
        for (const auto& [k, w] : want) {
          ASSERT_TRUE(got.count(k)) << name << ": field " << k << " missing in the C++ decode";
          // float32 decode against the Python float64 decode of the same raw value.
          EXPECT_NEAR(got[k], w, 1e-7 + 1e-6 * std::fabs(w)) << name << ": field " << k;
        }
        // Re-encode: the same frames, byte for byte.
        std::uint8_t t = tid;
        std::vector<VectorFrame> again;
        const hp::EncodeResult er = hp::send(msg, profile, t, [&](const hp::Frame& f) {
          again.push_back({f.id, std::vector<std::uint8_t>(f.data.begin(), f.data.begin() + f.len)});
        });
        ASSERT_EQ(er.error, hp::Error::kOk) << name;
        ASSERT_EQ(again.size(), frames.size()) << name;
        for (std::size_t i = 0; i < frames.size(); ++i) {
          EXPECT_EQ(again[i].id, frames[i].id) << name << " frame " << i;
          EXPECT_EQ(again[i].data, frames[i].data) << name << " frame " << i;
        }
      });
      ASSERT_EQ(e, hp::Error::kOk) << name << ": " << hp::error_name(e);
    });
  }
}

// The [[reject]] tables: well-framed messages with one field outside its spec `valid` rule. The C++ reassembler
// must deliver the payload (framing and CRC are right) and the decoder refuse it with the table's error, so the
// visitor that would apply the message is never called.
TEST(Vectors, CppCodecRefusesTheSharedRejectVectors) {
  const toml::table doc = load_vectors();
  const toml::array* rejects = doc["reject"].as_array();
  ASSERT_NE(rejects, nullptr) << "no [[reject]] tables";
  ASSERT_GE(rejects->size(), 10u);
  for (const auto& vnode : *rejects) {
    const toml::table& v = *vnode.as_table();
    const std::string name = v["name"].value_or(std::string{"?"});
    const hp::Profile profile = v["profile"].value_or(std::string{}) == "classic" ? hp::Profile::kClassic : hp::Profile::kFd;
    reassemble(v, name, profile, [&](const hp::FeedResult& done, const std::vector<VectorFrame>&) {
      bool applied = false;
      const hp::Error e = hp::decode_any(done.id, done.payload, [&](const auto&) { applied = true; });
      EXPECT_STREQ(hp::error_name(e), v["error"].value_or(std::string{}).c_str()) << name;
      EXPECT_FALSE(applied) << name;
    });
  }
}
