#include "hapticsim/contact/uniform_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hapticsim::contact {

namespace {
std::int64_t cell_of(double v, double inv) { return static_cast<std::int64_t>(std::floor(v * inv)); }
}  // namespace

std::uint32_t UniformGrid::bucket(std::int64_t i, std::int64_t j, std::int64_t k) const {
  // Large odd multipliers spread neighbouring cells over the table (Teschner et al. style hash).
  const auto h = static_cast<std::uint64_t>(i) * 73856093ULL ^ static_cast<std::uint64_t>(j) * 19349663ULL ^
                 static_cast<std::uint64_t>(k) * 83492791ULL;
  return static_cast<std::uint32_t>(h) & mask_;
}

void UniformGrid::build(std::span<const Vec3> positions, double cell_size) {
  if (!(cell_size > 0) || !std::isfinite(cell_size)) {
    throw std::invalid_argument("uniform grid: cell_size = " + std::to_string(cell_size) +
                                ": expected a finite value > 0 (m)");
  }
  cell_ = cell_size;
  pos_ = positions;
  std::uint32_t buckets = 1024;
  while (buckets < 2 * positions.size() && buckets < (1u << 30)) buckets <<= 1;
  mask_ = buckets - 1;
  bucket_begin_.assign(static_cast<std::size_t>(buckets) + 1, 0);
  stamp_.assign(buckets, 0);
  query_ = 0;
  const double inv = 1.0 / cell_;
  std::vector<std::uint32_t> of(positions.size());
  for (std::size_t n = 0; n < positions.size(); ++n) {
    const Vec3& p = positions[n];
    of[n] = bucket(cell_of(p.x, inv), cell_of(p.y, inv), cell_of(p.z, inv));
    ++bucket_begin_[of[n] + 1];
  }
  for (std::size_t b = 0; b < buckets; ++b) bucket_begin_[b + 1] += bucket_begin_[b];
  nodes_.resize(positions.size());
  loose_.clear();
  is_loose_.reserve(positions.size() + positions.size() / 8 + 256);
  is_loose_.assign(positions.size(), 0);
  std::vector<std::uint32_t> fill(bucket_begin_.begin(), bucket_begin_.end() - 1);
  for (std::size_t n = 0; n < positions.size(); ++n) nodes_[fill[of[n]]++] = static_cast<std::int32_t>(n);
}

void UniformGrid::add_loose(std::span<const Vec3> positions, std::span<const std::int32_t> nodes) {
  pos_ = positions;
  for (const std::int32_t n : nodes) {
    const auto u = static_cast<std::size_t>(n);
    if (u >= positions.size()) continue;
    if (u >= is_loose_.size()) is_loose_.resize(std::max(u + 1, 2 * is_loose_.size()), 0);
    if (is_loose_[u] != 0) continue;
    is_loose_[u] = 1;
    loose_.push_back(n);
  }
}

void UniformGrid::query(const Aabb& box, std::vector<std::int32_t>& out) const {
  if (pos_.empty()) return;
  const double inv = 1.0 / cell_;
  const std::int64_t i0 = cell_of(box.lo.x, inv), i1 = cell_of(box.hi.x, inv);
  const std::int64_t j0 = cell_of(box.lo.y, inv), j1 = cell_of(box.hi.y, inv);
  const std::int64_t k0 = cell_of(box.lo.z, inv), k1 = cell_of(box.hi.z, inv);
  const double cells = static_cast<double>(i1 - i0 + 1) * static_cast<double>(j1 - j0 + 1) * static_cast<double>(k1 - k0 + 1);
  if (!(cells <= static_cast<double>(pos_.size()))) {
    // A box covering more cells than there are nodes (a very fast tool): a linear scan is cheaper.
    for (std::size_t n = 0; n < pos_.size(); ++n)
      if (box.contains(pos_[n])) out.push_back(static_cast<std::int32_t>(n));
    return;
  }
  if (++query_ == 0) {  // stamp counter wrapped: clear once every 2^32 queries
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    query_ = 1;
  }
  for (std::int64_t k = k0; k <= k1; ++k)
    for (std::int64_t j = j0; j <= j1; ++j)
      for (std::int64_t i = i0; i <= i1; ++i) {
        const std::uint32_t b = bucket(i, j, k);
        if (stamp_[b] == query_) continue;
        stamp_[b] = query_;
        for (std::uint32_t m = bucket_begin_[b]; m < bucket_begin_[b + 1]; ++m) {
          const std::int32_t n = nodes_[m];
          if (is_loose_[static_cast<std::size_t>(n)] != 0) continue;  // tested below
          if (box.contains(pos_[static_cast<std::size_t>(n)])) out.push_back(n);
        }
      }
  for (const std::int32_t n : loose_)
    if (box.contains(pos_[static_cast<std::size_t>(n)])) out.push_back(n);
}

}  // namespace hapticsim::contact
