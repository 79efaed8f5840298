#pragma once
/// Union-find (disjoint sets) over the dense index range 0..n-1, with path halving. The smaller
/// index of two merged sets becomes the root, so the partition and its roots do not depend on
/// the order of the unions (results stay the same at any thread count).
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

namespace owt {

template <class Index = uint32_t>
class UnionFind {
 public:
  explicit UnionFind(std::size_t n = 0) { reset(n); }
  /// n singletons (keeps the allocation: cheap to reuse as scratch).
  void reset(std::size_t n) {
    parent_.resize(n);
    std::iota(parent_.begin(), parent_.end(), Index(0));
  }
  Index find(Index x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  /// Merges the sets of a and b; true when they were different sets.
  bool unite(Index a, Index b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    if (a < b) std::swap(a, b);
    parent_[a] = b;
    return true;
  }
  std::size_t size() const { return parent_.size(); }

 private:
  std::vector<Index> parent_;
};

}  // namespace owt
