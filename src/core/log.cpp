// Console logging and terminal progress bars (stderr, only on a terminal).
#include <owt/log.hpp>

#include <cstdio>
#include <mutex>

#include <unistd.h>

namespace owt {

namespace {
std::atomic<int> g_verbosity{int(Verbosity::normal)};
std::mutex g_out;
}  // namespace

void set_verbosity(Verbosity v) { g_verbosity = int(v); }
Verbosity verbosity() { return Verbosity(g_verbosity.load()); }

void log_info(const std::string& line) {
  if (verbosity() < Verbosity::normal) return;
  std::lock_guard<std::mutex> lock(g_out);
  std::fprintf(stderr, "%s\n", line.c_str());
}
void log_verbose(const std::string& line) {
  if (verbosity() < Verbosity::verbose) return;
  std::lock_guard<std::mutex> lock(g_out);
  std::fprintf(stderr, "%s\n", line.c_str());
}
void log_warning(const std::string& line) {
  if (verbosity() < Verbosity::normal) return;
  std::lock_guard<std::mutex> lock(g_out);
  std::fprintf(stderr, "owtbuild: warning: %s\n", line.c_str());
}

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()) {
  enabled_ = total_ > 0 && verbosity() >= Verbosity::normal && ::isatty(STDERR_FILENO);
}

Progress::~Progress() { done(); }

void Progress::advance(std::size_t n) {
  std::size_t c = count_ += n;
  if (!enabled_) return;
  long long now = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
  long long last = last_draw_ns_.load();
  if (now - last < 100000000LL && c < total_) return;
  if (!last_draw_ns_.compare_exchange_strong(last, now)) return;
  draw(false);
}

void Progress::done() {
  if (finished_) return;
  finished_ = true;
  if (enabled_) draw(true);
}

void Progress::draw(bool final) {
  std::size_t c = std::min(count_.load(), total_);
  double frac = double(c) / double(total_);
  int width = 30, filled = int(frac * width);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::lock_guard<std::mutex> lock(g_out);
  std::fprintf(stderr, "\r%-24s [%.*s%*s] %3d%% %6.1fs", label_.c_str(), filled,
               "##############################", width - filled, "", int(frac * 100), secs);
  if (final) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace owt
