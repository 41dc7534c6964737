// The broad phase of block 520 ([0081]: the environment divided into voxels): a uniform grid over
// the node positions. Cells are hashed into a fixed table and the nodes sorted by bucket (counting
// sort), so a build is O(N) with two flat arrays and a query visits only the cells the box covers.
// Queries allocate nothing once the output vector has grown.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/motion_box.hpp"
#include "hapticsim/contact/surface.hpp"

namespace hapticsim::contact {

using Aabb = core::Aabb<double>;

class UniformGrid {
 public:
  // cell_size > 0 (m); about the longest edge of the mesh is a good choice.
  void build(std::span<const Vec3> positions, double cell_size);

  // Appends to `out` every node whose position (as of build) lies inside `box`. Cost: O(cells
  // covered + nodes in them). Each node appears once.
  void query(const Aabb& box, std::vector<std::int32_t>& out) const;

  double cell_size() const { return cell_; }

  // After a local edit (a cut): `positions` is the node array now (it may have grown or moved) and `nodes`
  // (new or moved) are kept outside the cells and tested by every query until the next build. O(nodes).
  void add_loose(std::span<const Vec3> positions, std::span<const std::int32_t> nodes);
  std::size_t loose_count() const { return loose_.size(); }

 private:
  std::uint32_t bucket(std::int64_t i, std::int64_t j, std::int64_t k) const;

  double cell_ = 1.0;
  std::span<const Vec3> pos_;
  std::vector<std::uint32_t> bucket_begin_;  // size buckets + 1
  std::vector<std::int32_t> nodes_;          // node ids sorted by bucket
  std::uint32_t mask_ = 0;
  std::vector<std::int32_t> loose_;
  std::vector<std::uint8_t> is_loose_;  // per node; nodes beyond its size (added since the build) are loose
  // Buckets already visited by the current query (hash collisions would repeat nodes otherwise).
  mutable std::vector<std::uint32_t> stamp_;
  mutable std::uint32_t query_ = 0;
};

}  // namespace hapticsim::contact
