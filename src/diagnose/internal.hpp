#pragma once
/// Internal helpers shared by the diagnose sources (not part of the public API): thread-count
/// handling and the exact predicates implemented with CGAL in self_intersections.cpp, so that
/// CGAL stays in that one translation unit.
#include <owt/soup.hpp>
#include <owt/vec.hpp>

#include <tbb/task_arena.h>

#include <cstddef>
#include <utility>

namespace owt::diagnose_detail {

/// Runs `f` inside a TBB arena limited to `threads` workers (<= 0: all cores).
template <class F>
auto run_with_threads(int threads, F&& f) {
  int n = threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
  if (n < 1) n = 1;
  tbb::task_arena arena(n);
  return arena.execute(std::forward<F>(f));
}

/// Exact test (CGAL Epick filtered predicate): are a, b, c collinear (incl. coincident)?
bool exactly_collinear(const Vec3& a, const Vec3& b, const Vec3& c);

/// count_self_intersecting_pairs with CGAL::box_self_intersection_d as the broad phase instead
/// of the uniform grid (same exact pair test); kept to cross-check the grid in the tests.
std::size_t count_self_intersecting_pairs_cgal(const TriangleSoup& soup, int threads);

}  // namespace owt::diagnose_detail
