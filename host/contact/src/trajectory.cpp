#include "hapticsim/contact/trajectory.hpp"

#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace hapticsim::contact {

namespace {

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

std::vector<TrajectorySample> parse_trajectory_csv(std::string_view text, const std::string& file) {
  static constexpr std::array<const char*, 7> kNames{"t", "x", "y", "z", "ax", "ay", "az"};
  std::array<int, 7> col{-1, -1, -1, -1, -1, -1, -1};
  std::vector<TrajectorySample> out;
  std::istringstream in{std::string(text)};
  std::string line;
  int lineno = 0;
  bool header = false;
  std::size_t width = 0;
  auto fail = [&](const std::string& what) { throw std::invalid_argument(file + ":" + std::to_string(lineno) + ": " + what); };
  while (std::getline(in, line)) {
    ++lineno;
    const std::string l = trim(line);
    if (l.empty() || l[0] == '#') continue;
    const auto cells = split(l);
    if (!header) {
      for (std::size_t c = 0; c < cells.size(); ++c)
        for (std::size_t k = 0; k < kNames.size(); ++k)
          if (cells[c] == kNames[k]) col[k] = static_cast<int>(c);
      for (std::size_t k = 0; k < kNames.size(); ++k) {
        if (col[k] < 0) fail(std::string("header: column ") + kNames[k] + " missing: expected the columns t,x,y,z,ax,ay,az");
      }
      header = true;
      width = cells.size();
      continue;
    }
    if (cells.size() != width) {
      fail(std::to_string(cells.size()) + " columns: expected " + std::to_string(width) + " as in the header");
    }
    std::array<double, 7> v{};
    for (std::size_t k = 0; k < kNames.size(); ++k) {
      const std::string& s = cells[static_cast<std::size_t>(col[k])];
      char* end = nullptr;
      v[k] = std::strtod(s.c_str(), &end);
      if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v[k])) {
        fail(std::string("column ") + kNames[k] + " = '" + s + "': expected a finite number");
      }
    }
    TrajectorySample smp;
    smp.t = v[0];
    smp.point = {v[1], v[2], v[3]};
    smp.axis = {v[4], v[5], v[6]};
    const double an = core::norm(smp.axis);
    if (!(an > 0)) fail("columns ax,ay,az = (0, 0, 0): expected a non-zero tool axis");
    smp.axis = smp.axis / an;
    if (!out.empty() && !(smp.t > out.back().t)) {
      std::ostringstream o;
      o << "column t = " << smp.t << ": expected a time after the previous sample's " << out.back().t;
      fail(o.str());
    }
    out.push_back(smp);
  }
  if (!header) throw std::invalid_argument(file + ": empty: expected a header t,x,y,z,ax,ay,az and samples");
  return out;
}

std::vector<TrajectorySample> read_trajectory_csv(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::invalid_argument(file.string() + ": cannot open the trajectory CSV");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_trajectory_csv(ss.str(), file.string());
}

}  // namespace hapticsim::contact
