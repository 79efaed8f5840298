// Run report (report.json): per-stage time, peak memory, counts, warnings.
#include <owt/report.hpp>

#include <fstream>
#include <string>

#include <unistd.h>

namespace owt {

double peak_rss_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

double physical_memory_bytes() {
  long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page > 0 ? double(pages) * double(page) : 0;
}

StageTimer::StageTimer(std::string name) : start_(std::chrono::steady_clock::now()) {
  report_.name = std::move(name);
}

StageReport StageTimer::finish() {
  report_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  report_.peak_rss_mb = peak_rss_mb();
  return report_;
}

nlohmann::json RunReport::to_json() const {
  nlohmann::json j;
  j["format"] = "owtbuild-report/1";
  j["command"] = command;
  j["parameters"] = parameters;
  nlohmann::json st = nlohmann::json::array();
  double total = 0;
  for (const StageReport& s : stages) {
    st.push_back({{"name", s.name},
                  {"seconds", s.seconds},
                  {"peak_memory_mb", s.peak_rss_mb},
                  {"counts", s.counts},
                  {"warnings", s.warnings}});
    total += s.seconds;
  }
  j["stages"] = st;
  j["total_seconds"] = total;
  j["peak_memory_mb"] = peak_rss_mb();
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  return j;
}

}  // namespace owt
