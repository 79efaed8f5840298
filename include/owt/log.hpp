#pragma once
/// Console output: verbosity and terminal progress bars (stderr, only when it is a terminal).
#include <atomic>
#include <chrono>
#include <cstddef>
#include <string>

namespace owt {

enum class Verbosity { quiet = 0, normal = 1, verbose = 2 };
void set_verbosity(Verbosity v);
Verbosity verbosity();
/// Prints one line to stderr unless quiet ("owtbuild: warning: ..." style is the caller's).
void log_info(const std::string& line);
void log_verbose(const std::string& line);
void log_warning(const std::string& line);

/// Progress of a long loop; thread-safe advance(). Draws on stderr at most 10 times a second
/// when stderr is a terminal and verbosity is not quiet; silent otherwise.
class Progress {
 public:
  Progress(std::string label, std::size_t total);
  ~Progress();
  void advance(std::size_t n = 1);
  void done();

 private:
  void draw(bool final);
  std::string label_;
  std::size_t total_;
  std::atomic<std::size_t> count_{0};
  std::atomic<long long> last_draw_ns_{0};
  bool enabled_ = false, finished_ = false;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace owt
