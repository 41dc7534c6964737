#include "hapticsim/mesh/issue.hpp"

#include <algorithm>

namespace hapticsim::mesh {

const char* to_string(IssueKind kind) {
  switch (kind) {
    case IssueKind::kBadParameter: return "bad parameter";
    case IssueKind::kNonFiniteCoordinate: return "non-finite coordinate";
    case IssueKind::kIndexOutOfRange: return "index out of range";
    case IssueKind::kBadDelimitedIndex: return "malformed delimited index array";
    case IssueKind::kZeroAreaFace: return "zero-area face";
    case IssueKind::kDuplicateFace: return "duplicate face";
    case IssueKind::kNonManifoldEdge: return "non-manifold edge";
    case IssueKind::kInconsistentOrientation: return "inconsistent orientation";
    case IssueKind::kNonManifoldNode: return "non-manifold node";
    case IssueKind::kUnusedNode: return "unused node";
    case IssueKind::kBrokenInvariant: return "broken invariant";
    case IssueKind::kFileError: return "file error";
  }
  return "unknown issue";
}

std::string format_issue(const Issue& issue, const Context& ctx) {
  std::string s;
  if (!ctx.file.empty()) s += ctx.file + ": ";
  if (!ctx.object.empty()) s += std::string("object '") + ctx.object + "': ";
  if (!issue.element.empty()) {
    s += issue.element;
    if (issue.index != kNoIndex) s += std::string(" ") + std::to_string(issue.index);
  }
  if (!issue.value.empty()) s += std::string(issue.element.empty() ? "" : " = ") + issue.value;
  if (!issue.element.empty() || !issue.value.empty()) s += ": ";
  s += to_string(issue.kind);
  if (!issue.expected.empty()) s += std::string("; expected ") + issue.expected;
  return s;
}

namespace {
std::string summary(const Context& ctx, const std::vector<Issue>& issues) {
  if (issues.empty()) return "mesh error";
  std::string s = format_issue(issues.front(), ctx);
  if (issues.size() > 1) {
    s += std::string(" (and ") + std::to_string(issues.size() - 1) + " more:";
    const std::size_t shown = std::min<std::size_t>(issues.size(), 6);
    for (std::size_t i = 1; i < shown; ++i) s += std::string("\n  ") + format_issue(issues[i], ctx);
    if (shown < issues.size()) s += "\n  ...";
    s += ")";
  }
  return s;
}
}  // namespace

MeshError::MeshError(Context ctx, std::vector<Issue> issues)
    : std::runtime_error(summary(ctx, issues)), ctx_(std::move(ctx)), issues_(std::move(issues)) {}

bool MeshError::has(IssueKind kind) const {
  return std::any_of(issues_.begin(), issues_.end(), [kind](const Issue& i) { return i.kind == kind; });
}

}  // namespace hapticsim::mesh
