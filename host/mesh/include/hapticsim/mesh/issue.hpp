// Errors of the mesh library: a small closed set of kinds, each reported with where it was found
// (file, object, element and its index), the offending value and what was expected.
// Builders collect every issue they find (up to a cap) and throw MeshError once; validators and
// the invariants checker return the list so tests and tools can inspect it.
#pragma once

#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace hapticsim::mesh {

enum class IssueKind {
  kBadParameter,             // material or generator value out of range (k_r, mass, k_s, resolution ...)
  kNonFiniteCoordinate,      // NaN or Inf in a node position
  kIndexOutOfRange,          // a face refers to a node that does not exist
  kBadDelimitedIndex,        // the -1 delimited index array of [0035] is malformed
  kZeroAreaFace,             // repeated corner or collinear corners
  kDuplicateFace,            // two faces on the same three nodes
  kNonManifoldEdge,          // an edge with more than two faces
  kInconsistentOrientation,  // two faces traverse a shared edge in the same direction
  kNonManifoldNode,          // the faces around a node form more than one fan
  kUnusedNode,               // a node no face refers to
  kBrokenInvariant,          // check_invariants(): the half-spring structure is inconsistent
  kFileError,                // a file could not be read or written or does not parse
};

[[nodiscard]] const char* to_string(IssueKind kind);

inline constexpr std::size_t kNoIndex = std::numeric_limits<std::size_t>::max();

struct Issue {
  IssueKind kind{};
  std::string element;          // "face", "node", "edge", "half-spring", "material.ks", "index" ...
  std::size_t index = kNoIndex; // element index, kNoIndex when the issue is about the whole object
  std::string value;            // the offending value as text
  std::string expected;         // what would have been accepted
};

// Where the data came from, for messages: file (may be empty) and object name (may be empty).
struct Context {
  std::string file;
  std::string object;
};

// "<file>: object '<name>': face 12 = (3, 3, 7): zero-area face; expected three distinct, non-collinear nodes"
[[nodiscard]] std::string format_issue(const Issue& issue, const Context& ctx);

class MeshError : public std::runtime_error {
 public:
  MeshError(Context ctx, std::vector<Issue> issues);
  [[nodiscard]] const Context& context() const { return ctx_; }
  [[nodiscard]] const std::vector<Issue>& issues() const { return issues_; }
  [[nodiscard]] bool has(IssueKind kind) const;

 private:
  Context ctx_;
  std::vector<Issue> issues_;
};

// At most this many issues are collected before a builder stops looking (a broken file can have millions).
inline constexpr std::size_t kMaxIssues = 64;

}  // namespace hapticsim::mesh
