// hapticsim-dds-publish: publishes a small synthetic scene (a 4x4-node sheet with a moving dent, a tool and its
// force) on every topic, for checking viewers, recorders and the Python binding without a device.
//   hapticsim-dds-publish [--domain N] [--seconds S] [--rate HZ] [--config XML-or-file://URI]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "hapticsim/dds/state_publisher.hpp"

namespace {

bool parse_number(const char* text, double* out) {
  char* end = nullptr;
  *out = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(*out);
}

int usage(const char* why) {
  std::fprintf(stderr, "hapticsim-dds-publish: %s (see --help)\n", why);
  return 2;
}

constexpr const char* kHelp =
    "usage: hapticsim-dds-publish [--domain N] [--seconds S] [--rate HZ] [--config XML|file://PATH]\n"
    "A synthetic scene (a 4x4-node sheet with a moving dent, a tool and its force) on every topic, for checking\n"
    "viewers and recorders without a device. Loopback only unless --config says otherwise (host/dds/README.md).\n"
    "  --domain N       DDS domain id, 0..230 (default 0)\n"
    "  --seconds S      how long to publish, s, > 0 (default 2)\n"
    "  --rate HZ        positions, tool and force samples per second, (0, 10000] (default 60)\n"
    "  --config C       Cyclone DDS XML, inline or file://PATH (default the compiled-in loopback one)\n"
    "exit status: 0 done, 1 DDS could not start, 2 bad command line (one line on stderr).\n";

}  // namespace

int main(int argc, char** argv) {
  hapticsim::dds::PublisherOptions options;
  double seconds = 2.0, rate = 60.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kHelp, stdout);
      return 0;
    }
    if (a != "--domain" && a != "--seconds" && a != "--rate" && a != "--config") {
      return usage(("unknown option '" + a + "'").c_str());
    }
    if (i + 1 >= argc) return usage(("missing value after " + a).c_str());
    double v = 0;
    if (a == "--config") {
      options.config = argv[++i];
      continue;
    }
    if (!parse_number(argv[++i], &v)) return usage(("bad number for " + a + ": '" + argv[i] + "'").c_str());
    if (a == "--domain" && v >= 0 && v <= 230) options.domain_id = static_cast<uint32_t>(v);
    else if (a == "--seconds" && v > 0) seconds = v;
    else if (a == "--rate" && v > 0 && v <= 10000) rate = v;
    else return usage((a + " '" + argv[i] + "': out of range (see the bounds in --help)").c_str());
  }
  std::string error;
  auto pub = hapticsim::dds::StatePublisher::create(options, &error);
  if (!pub) {
    std::fprintf(stderr, "hapticsim-dds-publish: %s\n", error.c_str());
    return 1;
  }
  constexpr int kSide = 4;
  constexpr float kPitch = 0.01f;
  std::vector<uint32_t> triangles;
  for (uint32_t r = 0; r + 1 < kSide; ++r)
    for (uint32_t c = 0; c + 1 < kSide; ++c) {
      const uint32_t a = r * kSide + c, b = a + 1, d = a + kSide, e = d + 1;
      triangles.insert(triangles.end(), {a, b, e, a, e, d});
    }
  pub->publish_topology(0, "sheet", 1, kSide * kSide, triangles);
  hapticsim_dds_ContactEvent contact{};
  contact.kind = hapticsim_dds_CONTACT_START;
  contact.face = 4;
  pub->publish_contact(contact);
  // The board's patch around contact face 4 (nodes 5, 6, 9 and their neighbours; the ring beyond them).
  const std::vector<uint32_t> patch_faces{4, 5, 1, 7};
  const std::vector<uint32_t> patch_nodes{5, 6, 9, 10, 1, 2};
  const std::vector<uint32_t> patch_ring{0, 3, 4, 8, 13, 14};
  hapticsim::dds::BoardPatchSample patch;
  patch.patch_id = 7;
  patch.revision = 1;
  patch.contact_face = 4;
  patch.faces = patch_faces;
  patch.nodes = patch_nodes;
  patch.ring_nodes = patch_ring;
  pub->publish_patch(patch);

  const auto period = std::chrono::duration<double>(1.0 / rate);
  const int frames = static_cast<int>(seconds * rate);
  std::vector<float> xyz(kSide * kSide * 3);
  auto next = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate;
    const uint64_t t_ns = static_cast<uint64_t>(t * 1e9);
    const float depth = 0.003f * static_cast<float>(0.5 - 0.5 * std::cos(2.0 * M_PI * t));
    for (int n = 0; n < kSide * kSide; ++n) {
      const float x = static_cast<float>(n % kSide) * kPitch, y = static_cast<float>(n / kSide) * kPitch;
      const float dx = x - 0.015f, dy = y - 0.015f;
      xyz[3 * n] = x;
      xyz[3 * n + 1] = y;
      xyz[3 * n + 2] = -depth * std::exp(-(dx * dx + dy * dy) / (2 * 0.008f * 0.008f));
    }
    pub->publish_positions(0, 1, t_ns, xyz);
    hapticsim_dds_ToolState tool{};
    tool.sim_time_ns = t_ns;
    tool.point = {0.015f, 0.015f, -depth};
    tool.axis = {0, 0, -1};
    tool.in_contact = true;
    tool.contact_face = 4;
    pub->publish_tool(tool);
    hapticsim_dds_ForceState force{};
    force.sim_time_ns = t_ns;
    force.force = {0, 0, 200.0f * depth};
    force.normal = 200.0f * depth;
    force.bar = force.normal;
    pub->publish_force(force);
    pub->publish_device(0, t_ns, "synthetic", 3, 0, 10000.0f, 1000.0f, 0.25f, true);
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    std::this_thread::sleep_until(next);
  }
  std::printf("published %d frames on domain %u (matched position readers: %d)\n", frames, options.domain_id,
              pub->matched_position_readers());
  return 0;
}
