#pragma once
/// Run report: per stage seconds, peak memory, counts and warnings, written as report.json.
#include <nlohmann/json.hpp>

#include <chrono>
#include <string>
#include <vector>

namespace owt {

struct StageReport {
  std::string name;
  double seconds = 0;
  double peak_rss_mb = 0;  ///< process peak resident set size at the end of the stage
  nlohmann::json counts = nlohmann::json::object();
  std::vector<std::string> warnings;
};

struct RunReport {
  std::string command;
  nlohmann::json parameters = nlohmann::json::object();
  std::vector<StageReport> stages;
  nlohmann::json extra = nlohmann::json::object();  ///< e.g. per-building status
  nlohmann::json to_json() const;
};

/// Measures one stage: construct at its start, call finish() at its end.
class StageTimer {
 public:
  explicit StageTimer(std::string name);
  StageReport& report() { return report_; }
  /// Fills seconds and peak memory and returns the finished report.
  StageReport finish();

 private:
  StageReport report_;
  std::chrono::steady_clock::time_point start_;
};

/// Peak resident set size of this process in MiB (VmHWM), 0 when unknown.
double peak_rss_mb();
/// Physical memory of this machine in bytes.
double physical_memory_bytes();

}  // namespace owt
