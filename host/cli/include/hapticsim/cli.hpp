// The command-line contract of the project's C++ programs: --help (or -h) prints every option with its default
// and unit and the exit statuses on stdout, exit 0; a bad command line is one line on stderr naming the program,
// the option, the value and what was expected, exit 2. Header only (hapticsim_cli).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace hapticsim::cli {

inline constexpr int kExitUsage = 2;

[[noreturn]] inline void usage_error(std::string_view prog, const std::string& message) {
  std::fprintf(stderr, "%.*s: %s (see --help)\n", static_cast<int>(prog.size()), prog.data(), message.c_str());
  std::exit(kExitUsage);
}

// Whether --help or -h is among the arguments.
[[nodiscard]] inline bool wants_help(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--help" || a == "-h") return true;
  }
  return false;
}

// Prints help on stdout and exits 0 when --help or -h is among the arguments.
inline void help_on_request(int argc, char** argv, const char* help) {
  if (!wants_help(argc, argv)) return;
  std::fputs(help, stdout);
  std::exit(0);
}

// For a program without options: help_on_request, then exit 2 on any argument.
inline void no_options(int argc, char** argv, std::string_view prog, const char* help) {
  help_on_request(argc, argv, help);
  if (argc > 1) usage_error(prog, std::string("unexpected argument '") + argv[1] + "': this program takes no options");
}

// The value of `opt` as a finite number in [lo, hi], or a usage error naming both.
[[nodiscard]] inline double number(std::string_view prog, std::string_view opt, std::string_view value, double lo,
                                   double hi) {
  double x = 0;
  const char* end = value.data() + value.size();
  const auto r = std::from_chars(value.data(), end, x);
  if (value.empty() || r.ec != std::errc{} || r.ptr != end || !std::isfinite(x) || x < lo || x > hi) {
    char range[96];
    std::snprintf(range, sizeof range, "[%g, %g]", lo, hi);
    usage_error(prog, std::string(opt) + " '" + std::string(value) + "': expected a number in " + range);
  }
  return x;
}

}  // namespace hapticsim::cli
