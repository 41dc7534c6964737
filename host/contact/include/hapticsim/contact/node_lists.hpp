// One list of ids per node in a flat array, editable per node without touching the others: built as a CSR;
// a list set longer than its slot moves to the end of the array (with room to grow) and its old slot is left
// unused until a compaction, which runs when most of the array is unused (amortised over the edits). For the
// adjacency a cut edits locally (node -> faces, node -> edges). Reads O(1); set() O(list), amortised.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace hapticsim::contact {

class NodeLists {
 public:
  // Node n's list is items[begin[n] .. begin[n + 1]) (begin has node count + 1 entries).
  void assign_csr(std::span<const std::int32_t> begin, std::span<const std::int32_t> items);
  [[nodiscard]] std::span<const std::int32_t> get(std::size_t n) const {
    return {items_.data() + begin_[n], static_cast<std::size_t>(end_[n] - begin_[n])};
  }
  // Nodes added get empty lists; nodes removed drop theirs.
  void resize(std::size_t nodes);
  void set(std::size_t n, std::span<const std::int32_t> items);
  [[nodiscard]] std::size_t size() const { return begin_.size(); }

 private:
  void compact();
  std::vector<std::uint32_t> begin_, end_, cap_;
  std::vector<std::int32_t> items_;
  std::size_t unused_ = 0;
};

}  // namespace hapticsim::contact
