// protocol_frame_table: prints the worst-case frame bits of protocol/frame_timing.hpp as the JSON table that the
// Python bus-load report reads (protocol/generated/frame_bits.json), so Python carries no second formula.
//   protocol_frame_table               the table on stdout
//   protocol_frame_table --check FILE  exit 0 when FILE holds exactly that table, 1 (with a hint) when not
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "protocol/frame_timing.hpp"

namespace {

namespace hp = hapticsim::protocol;

void row(std::ostringstream& o, const char* key, std::size_t max_len, bool fd, bool data_phase, bool last) {
  o << "    \"" << key << "\": [";
  for (std::size_t n = 0; n <= max_len; ++n) {
    const hp::FrameBits b = hp::worst_case_frame_bits(n, fd, fd);
    o << (n == 0 ? "" : ", ") << (data_phase ? b.data_bits : b.nominal_bits);
  }
  o << "]" << (last ? "\n" : ",\n");
}

std::string table() {
  std::ostringstream o;
  o << "{\n"
    << "  \"generated_by\": \"protocol_frame_table (protocol/tools/frame_table.cpp); do not edit\",\n"
    << "  \"contract\": \"worst-case bits of a standard-id data frame (protocol/frame_timing.hpp), index = data "
       "length in bytes, intermission included; fd_brs: CAN FD with bit rate switch\",\n"
    << "  \"classic\": {\n";
  row(o, "nominal_bits", 8, false, false, true);
  o << "  },\n  \"fd_brs\": {\n";
  row(o, "nominal_bits", 64, true, false, false);
  row(o, "data_bits", 64, true, true, true);
  o << "  }\n}\n";
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  const std::string t = table();
  if (argc == 1) {
    std::cout << t;
    return 0;
  }
  if (argc == 3 && std::strcmp(argv[1], "--check") == 0) {
    std::ifstream in(argv[2], std::ios::binary);
    std::ostringstream have;
    have << in.rdbuf();
    if (in.is_open() && have.str() == t) return 0;
    std::cerr << argv[2] << " is stale: regenerate it with protocol_frame_table > " << argv[2] << "\n";
    return 1;
  }
  if (argc == 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    std::cout << "usage: protocol_frame_table [--check FILE]\n"
                 "The worst-case frame bits (bit counts per payload length, classic and CAN FD) of\n"
                 "protocol/frame_timing.hpp as JSON, the table protocol/generated/frame_bits.json holds.\n"
                 "  (no option)    the table on stdout\n"
                 "  --check FILE   compare FILE with the table\n"
                 "exit status: 0 printed, or FILE matches; 1 FILE is stale (with a hint); 2 bad command line (one\n"
                 "line on stderr).\n";
    return 0;
  }
  std::cerr << "protocol_frame_table: " << (argc > 1 ? "unexpected argument '" + std::string(argv[1]) + "'" : "")
            << " (usage: protocol_frame_table [--check FILE], see --help)\n";
  return 2;
}
