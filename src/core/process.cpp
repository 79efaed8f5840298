/// Process setup: huge-page malloc re-exec, interrupt cleanup of staged outputs, one-line
/// errors for escaping exceptions. See owt/process.hpp.
#include <owt/process.hpp>

#include <pthread.h>
#include <signal.h>

#include <csignal>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace owt {

void reexec_with_huge_page_malloc(char** argv) {
  if (std::getenv("OWT_NO_HUGEPAGES")) return;
  const char* old = std::getenv("GLIBC_TUNABLES");
  if (old && std::strstr(old, "glibc.malloc.hugetlb")) return;
  std::string t = old && *old ? std::string(old) + ":glibc.malloc.hugetlb=1" : "glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", t.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  // exec failed: carry on without huge pages (the variable stays set, so no second attempt).
}

namespace {

std::recursive_mutex& registry_mutex() {
  static std::recursive_mutex m;
  return m;
}
std::vector<std::string>& registry() {
  static std::vector<std::string> r;
  return r;
}

[[noreturn]] void on_terminate() {
  std::string what = "unexpected internal error";
  if (std::exception_ptr e = std::current_exception()) {
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& ex) {
      what = ex.what();
    } catch (...) {
    }
  }
  {
    // Interrupted output must not survive an escaping exception either.
    std::unique_lock<std::recursive_mutex> lock(registry_mutex(), std::try_to_lock);
    if (lock.owns_lock())
      for (const std::string& p : registry()) {
        std::error_code ec;
        std::filesystem::remove_all(p, ec);
      }
  }
  std::fprintf(stderr, "owtbuild: error: %s\n", what.c_str());
  std::fflush(stderr);
  std::_Exit(1);
}

void watch_signals(sigset_t set) {
  int sig = 0;
  while (sigwait(&set, &sig) != 0) {
  }
  // The registry stays locked until the process is gone, so no commit can start meanwhile.
  registry_mutex().lock();
  for (const std::string& p : registry()) {
    std::error_code ec;
    std::filesystem::remove_all(p, ec);
  }
  registry().clear();
  std::fprintf(stderr, "owtbuild: interrupted by signal %d (%s); unfinished output removed\n", sig, strsignal(sig));
  std::fflush(stderr);
  // Die of the signal, as if it had not been caught (exit status 128 + sig for the shell).
  std::signal(sig, SIG_DFL);
  sigset_t one;
  sigemptyset(&one);
  sigaddset(&one, sig);
  pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
  raise(sig);
  std::_Exit(128 + sig);
}

}  // namespace

void install_signal_cleanup() {
  std::set_terminate(on_terminate);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  if (pthread_sigmask(SIG_BLOCK, &set, nullptr) != 0) return;
  std::thread(watch_signals, set).detach();
}

void register_cleanup(const std::string& path) {
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  registry().push_back(path);
}

void unregister_cleanup(const std::string& path) {
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  auto& r = registry();
  auto it = std::find(r.begin(), r.end(), path);
  if (it != r.end()) r.erase(it);
}

void without_interrupt_cleanup(const std::function<void()>& fn) {
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  fn();
}

bool process_alive(long pid) {
  if (pid <= 0) return false;
  return ::kill(pid_t(pid), 0) == 0 || errno == EPERM;
}

}  // namespace owt
