#include "hapticsim/contact/node_lists.hpp"

#include <algorithm>

namespace hapticsim::contact {

void NodeLists::assign_csr(std::span<const std::int32_t> begin, std::span<const std::int32_t> items) {
  const std::size_t n = begin.empty() ? 0 : begin.size() - 1;
  begin_.resize(n);
  end_.resize(n);
  cap_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    begin_[i] = static_cast<std::uint32_t>(begin[i]);
    end_[i] = static_cast<std::uint32_t>(begin[i + 1]);
    cap_[i] = end_[i] - begin_[i];
  }
  // Room for the lists a local edit moves, and for added nodes.
  items_.reserve(items.size() + items.size() / 4 + 256);
  items_.assign(items.begin(), items.end());
  for (auto* v : {&begin_, &end_, &cap_}) v->reserve(n + n / 8 + 256);
  unused_ = 0;
}

void NodeLists::resize(std::size_t nodes) {
  for (std::size_t i = nodes; i < begin_.size(); ++i) unused_ += cap_[i];
  const auto end = static_cast<std::uint32_t>(items_.size());
  begin_.resize(nodes, end);
  end_.resize(nodes, end);
  cap_.resize(nodes, 0);
}

void NodeLists::compact() {
  std::vector<std::int32_t> items;
  items.reserve(items_.size() - unused_);
  for (std::size_t i = 0; i < begin_.size(); ++i) {
    const auto b = static_cast<std::uint32_t>(items.size());
    items.insert(items.end(), items_.begin() + begin_[i], items_.begin() + end_[i]);
    begin_[i] = b;
    end_[i] = static_cast<std::uint32_t>(items.size());
    cap_[i] = end_[i] - b;
  }
  items_.swap(items);
  unused_ = 0;
}

void NodeLists::set(std::size_t n, std::span<const std::int32_t> items) {
  const auto len = static_cast<std::uint32_t>(items.size());
  const std::uint32_t old = end_[n] - begin_[n];
  if (len > cap_[n]) {
    if (unused_ > items_.size() / 2 + 64) compact();
    unused_ += cap_[n];
    begin_[n] = static_cast<std::uint32_t>(items_.size());
    cap_[n] = 2 * len + 2;
    items_.resize(items_.size() + cap_[n]);
    unused_ += cap_[n];
  } else {
    unused_ += old;
  }
  std::copy(items.begin(), items.end(), items_.begin() + begin_[n]);
  end_[n] = begin_[n] + len;
  unused_ -= len;
}

}  // namespace hapticsim::contact
