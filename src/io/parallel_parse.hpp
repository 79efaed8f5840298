/// Parallel parsing of the parts of a multi-file input (production tiles, 3D Tiles contents,
/// 3MX node files) with deterministic errors: every part is attempted, and when some fail, the
/// error of the first failing part in the input's own order (not the first to happen) is rethrown.
#pragma once

#include <owt/log.hpp>

#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <cstddef>
#include <exception>
#include <map>
#include <mutex>
#include <string>

namespace owt::io_detail {

/// The errors of parallel work items, keyed by each item's place in the input's order.
/// run() may be called from any thread; rethrow_first() once the work is done.
template <class Key>
class FirstError {
 public:
  /// Runs f(); an exception it throws is kept under `key` (the first one per key).
  template <class F>
  void run(const Key& key, F&& f) {
    try {
      f();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      errors_.emplace(key, std::current_exception());
    }
  }
  /// Rethrows the error with the smallest key; nothing when no item failed.
  void rethrow_first() const {
    if (!errors_.empty()) std::rethrow_exception(errors_.begin()->second);
  }

 private:
  std::mutex mutex_;
  std::map<Key, std::exception_ptr> errors_;
};

/// Calls parse(i) for every i in [0, n) in parallel inside `arena`, one item per task (parts
/// differ much in size), with a progress bar `label` advanced per item; then rethrows the
/// error of the smallest failing i. parse must write only data of its own item.
template <class F>
void parallel_parse(tbb::task_arena& arena, std::size_t n, const std::string& label, F&& parse) {
  FirstError<std::size_t> errors;
  Progress progress(label, n);
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
      errors.run(i, [&] { parse(i); });
      progress.advance();
    }, tbb::simple_partitioner());
  });
  progress.done();
  errors.rethrow_first();
}

}  // namespace owt::io_detail
