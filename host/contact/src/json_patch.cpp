// A small strict JSON reader (objects, arrays, numbers, strings without escapes beyond \" \\ \/ \n
// \t, true/false/null) that remembers the line of every value for error messages, and the
// conversion of a JSON patch into a SpringMesh.
#include "hapticsim/contact/json_patch.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace hapticsim::contact {

namespace {

struct Json {
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = Kind::kNull;
  double number = 0;
  bool boolean = false;
  std::string text;
  std::vector<Json> items;
  std::map<std::string, Json> members;
  int line = 1;
};

class Parser {
 public:
  Parser(std::string_view s, const std::string& file) : s_(s), file_(file) {}

  Json document() {
    Json v = value(0);
    skip();
    if (i_ != s_.size()) fail("trailing characters after the JSON value");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument(file_ + ":" + std::to_string(line_) + ": " + what);
  }
  void skip() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\r' || s_[i_] == '\n')) {
      if (s_[i_] == '\n') ++line_;
      ++i_;
    }
  }
  bool take(char c) {
    skip();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!take(c)) fail(std::string("expected '") + c + "'");
  }
  Json value(int depth) {
    if (depth > 64) fail("nesting deeper than 64 levels");
    skip();
    if (i_ >= s_.size()) fail("unexpected end of input: expected a value");
    Json v;
    v.line = line_;
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      v.kind = Json::Kind::kObject;
      if (take('}')) return v;
      do {
        skip();
        if (i_ >= s_.size() || s_[i_] != '"') fail("expected a string key");
        const std::string key = string();
        expect(':');
        v.members[key] = value(depth + 1);
      } while (take(','));
      expect('}');
    } else if (c == '[') {
      ++i_;
      v.kind = Json::Kind::kArray;
      if (take(']')) return v;
      do {
        v.items.push_back(value(depth + 1));
      } while (take(','));
      expect(']');
    } else if (c == '"') {
      v.kind = Json::Kind::kString;
      v.text = string();
    } else if (s_.substr(i_, 4) == "true") {
      v.kind = Json::Kind::kBool;
      v.boolean = true;
      i_ += 4;
    } else if (s_.substr(i_, 5) == "false") {
      v.kind = Json::Kind::kBool;
      i_ += 5;
    } else if (s_.substr(i_, 4) == "null") {
      i_ += 4;
    } else {
      const std::string tok(s_.substr(i_, std::min<std::size_t>(64, s_.size() - i_)));
      char* end = nullptr;
      errno = 0;
      v.number = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str()) fail("unexpected character '" + std::string(1, c) + "': expected a value");
      i_ += static_cast<std::size_t>(end - tok.c_str());
      v.kind = Json::Kind::kNumber;
    }
    return v;
  }
  std::string string() {
    ++i_;  // opening quote
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c == '\n') fail("newline inside a string");
      if (c == '\\') {
        if (i_ >= s_.size()) break;
        const char e = s_[i_++];
        c = e == 'n' ? '\n' : e == 't' ? '\t' : e;
        if (e != 'n' && e != 't' && e != '"' && e != '\\' && e != '/') fail(std::string("unsupported escape \\") + e);
      }
      out.push_back(c);
    }
    if (i_ >= s_.size()) fail("unterminated string");
    ++i_;
    return out;
  }

  std::string_view s_;
  const std::string& file_;
  std::size_t i_ = 0;
  int line_ = 1;
};

std::string shown(const Json& v) {
  switch (v.kind) {
    case Json::Kind::kNull: return "null";
    case Json::Kind::kBool: return v.boolean ? "true" : "false";
    case Json::Kind::kNumber: {
      std::ostringstream o;
      o << v.number;
      return o.str();
    }
    case Json::Kind::kString: return "\"" + v.text + "\"";
    case Json::Kind::kArray: return "an array of " + std::to_string(v.items.size());
    case Json::Kind::kObject: return "an object";
  }
  return "?";
}

class Reader {
 public:
  Reader(const Json& root, const std::string& file) : root_(root), file_(file) {}

  [[noreturn]] void fail(const Json& at, const std::string& key, long index, const std::string& expected) const {
    std::string where = key;
    if (index >= 0) where += "[" + std::to_string(index) + "]";
    throw std::invalid_argument(file_ + ":" + std::to_string(at.line) + ": " + where + " = " + shown(at) + ": expected " +
                                expected);
  }
  const Json* find(const std::string& key) const {
    const auto it = root_.members.find(key);
    return it == root_.members.end() || it->second.kind == Json::Kind::kNull ? nullptr : &it->second;
  }
  const Json& need(const std::string& key) const {
    const Json* v = find(key);
    if (v == nullptr) {
      throw std::invalid_argument(file_ + ":" + std::to_string(root_.line) + ": " + key + ": missing; expected " +
                                  "the key (see host/contact/include/hapticsim/contact/json_patch.hpp)");
    }
    return *v;
  }
  double number(const Json& v, const std::string& key, long index, double lo, const char* expected) const {
    if (v.kind != Json::Kind::kNumber || !std::isfinite(v.number) || !(v.number >= lo)) fail(v, key, index, expected);
    return v.number;
  }
  // An array of `count` rows of `width` numbers.
  std::vector<std::vector<double>> rows(const std::string& key, std::size_t width, long count = -1) const {
    const Json& a = need(key);
    if (a.kind != Json::Kind::kArray) fail(a, key, -1, "an array of [" + std::to_string(width) + " numbers]");
    if (count >= 0 && a.items.size() != static_cast<std::size_t>(count)) {
      fail(a, key, -1, std::to_string(count) + " rows (one per node)");
    }
    std::vector<std::vector<double>> out;
    for (std::size_t k = 0; k < a.items.size(); ++k) {
      const Json& r = a.items[k];
      if (r.kind != Json::Kind::kArray || r.items.size() != width) {
        fail(r, key, static_cast<long>(k), "an array of " + std::to_string(width) + " numbers");
      }
      std::vector<double> row;
      for (const Json& x : r.items) {
        if (x.kind != Json::Kind::kNumber || !std::isfinite(x.number)) {
          fail(x, key, static_cast<long>(k), "finite numbers");
        }
        row.push_back(x.number);
      }
      out.push_back(row);
    }
    return out;
  }
  // A per-element array of `count` numbers >= lo, or one number for all; `fallback` if absent and
  // has_fallback.
  std::vector<double> per(const std::string& key, std::size_t count, double lo, const char* expected, bool required,
                          double fallback = 0) const {
    const Json* v = find(key);
    if (v == nullptr) {
      if (required) need(key);
      return std::vector<double>(count, fallback);
    }
    if (v->kind == Json::Kind::kNumber) return std::vector<double>(count, number(*v, key, -1, lo, expected));
    if (v->kind != Json::Kind::kArray || v->items.size() != count) {
      fail(*v, key, -1, "a number or an array of " + std::to_string(count) + " numbers");
    }
    std::vector<double> out;
    for (std::size_t k = 0; k < count; ++k) out.push_back(number(v->items[k], key, static_cast<long>(k), lo, expected));
    return out;
  }
  std::vector<std::int32_t> indices(const std::vector<double>& row, const Json& at, const std::string& key, std::size_t k,
                                    std::size_t n) const {
    std::vector<std::int32_t> out;
    for (const double x : row) {
      if (!(x >= 0 && x < static_cast<double>(n) && x == std::floor(x))) {
        fail(at.items[k], key, static_cast<long>(k), "node indices in [0, " + std::to_string(n) + ")");
      }
      out.push_back(static_cast<std::int32_t>(x));
    }
    return out;
  }

  const Json& root_;
  const std::string& file_;
};

}  // namespace

SpringMesh parse_json_patch(std::string_view text, const std::string& file) {
  const Json root = Parser(text, file).document();
  if (root.kind != Json::Kind::kObject) {
    throw std::invalid_argument(file + ":" + std::to_string(root.line) + ": the document is " + shown(root) +
                                ": expected a JSON object with the patch arrays");
  }
  const Reader rd(root, file);
  SpringMesh m;
  for (const auto& r : rd.rows("positions", 3)) m.position.push_back({r[0], r[1], r[2]});
  const std::size_t n = m.position.size();
  if (n == 0) rd.fail(rd.need("positions"), "positions", -1, "at least 3 nodes");
  if (rd.find("homes") != nullptr) {
    for (const auto& r : rd.rows("homes", 3, static_cast<long>(n))) m.home.push_back({r[0], r[1], r[2]});
  } else {
    m.home = m.position;
  }
  m.mass = rd.per("masses", n, 0, "finite > 0 (kg)", true);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(m.mass[i] > 0)) rd.fail(rd.need("masses"), "masses", static_cast<long>(i), "finite > 0 (kg)");
  }
  const auto hks = rd.per("home_ks", n, 0, "finite >= 0 (N/m)", true);
  const auto hkd = rd.per("home_kd", n, 0, "finite >= 0 (N s/m)", false, 0);
  for (std::size_t i = 0; i < n; ++i) m.home_spring.push_back({hks[i], hkd[i], 0});

  const Json& springs = rd.need("springs");
  const auto srows = rd.rows("springs", 2);
  for (std::size_t k = 0; k < srows.size(); ++k) {
    const auto ij = rd.indices(srows[k], springs, "springs", k, n);
    if (ij[0] == ij[1]) rd.fail(springs.items[k], "springs", static_cast<long>(k), "two distinct nodes");
    m.edges.push_back({ij[0], ij[1]});
  }
  const std::size_t e = m.edges.size();
  const auto sks = rd.per("spring_ks", e, 0, "finite >= 0 (N/m)", true);
  const auto skd = rd.per("spring_kd", e, 0, "finite >= 0 (N s/m)", false, 0);
  std::vector<double> rest;
  if (rd.find("spring_rest") != nullptr) {
    rest = rd.per("spring_rest", e, 0, "finite >= 0 (m)", true);
  } else {
    for (const auto& ed : m.edges) {
      rest.push_back(core::norm(m.home[static_cast<std::size_t>(ed[1])] - m.home[static_cast<std::size_t>(ed[0])]));
    }
  }
  for (std::size_t k = 0; k < e; ++k) m.edge_params.push_back({sks[k], skd[k], rest[k]});

  const Json& faces = rd.need("faces");
  const auto frows = rd.rows("faces", 3);
  for (std::size_t k = 0; k < frows.size(); ++k) {
    const auto abc = rd.indices(frows[k], faces, "faces", k, n);
    m.triangles.push_back({abc[0], abc[1], abc[2]});
  }
  if (m.triangles.empty()) rd.fail(faces, "faces", -1, "at least one face");
  if (const Json* ring = rd.find("ring")) {
    if (ring->kind != Json::Kind::kArray || ring->items.size() != n) {
      rd.fail(*ring, "ring", -1, "an array of " + std::to_string(n) + " booleans (one per node)");
    }
    for (std::size_t i = 0; i < n; ++i) {
      const Json& b = ring->items[i];
      if (b.kind == Json::Kind::kBool) {
        m.pinned.push_back(b.boolean ? 1 : 0);
      } else if (b.kind == Json::Kind::kNumber && (b.number == 0 || b.number == 1)) {
        m.pinned.push_back(b.number != 0 ? 1 : 0);
      } else {
        rd.fail(b, "ring", static_cast<long>(i), "true/false or 0/1");
      }
    }
  }
  if (rd.find("friction") != nullptr) {
    m.face_friction = rd.per("friction", m.triangles.size(), 0, "finite >= 0", true);
  }
  validate_spring_mesh(m, file);
  return m;
}

SpringMesh read_json_patch(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::invalid_argument(file.string() + ": cannot open the JSON patch");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_json_patch(ss.str(), file.string());
}

}  // namespace hapticsim::contact
