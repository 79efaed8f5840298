// Local scheduler (owt/site.hpp): tile commands as child processes, several at once.
#include <owt/site.hpp>

#include <owt/log.hpp>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <map>

extern char** environ;

namespace owt {

namespace {

std::vector<char*> c_argv(const std::vector<std::string>& argv) {
  std::vector<char*> a;
  for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  return a;
}

int status_code(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

pid_t spawn(const std::vector<std::string>& argv, int out_fd) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (out_fd >= 0) posix_spawn_file_actions_adddup2(&fa, out_fd, 1);
  std::vector<char*> a = c_argv(argv);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, a[0], &fa, nullptr, a.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

}  // namespace

int run_process(const std::vector<std::string>& argv, std::string* out) {
  int fds[2] = {-1, -1};
  if (out && ::pipe2(fds, O_CLOEXEC) != 0) return 127;
  const pid_t pid = spawn(argv, out ? fds[1] : -1);
  if (out) ::close(fds[1]);
  if (pid < 0) {
    if (out) ::close(fds[0]);
    return 127;
  }
  if (out) {
    char buf[4096];
    ssize_t n;
    while ((n = ::read(fds[0], buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR))
      if (n > 0) out->append(buf, std::size_t(n));
    ::close(fds[0]);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return 1;
  return status_code(status);
}

std::vector<std::string> tile_command(const BatchParams& params, const std::string& input, const std::string& plan_path,
                                      const std::string& k) {
  std::vector<std::string> argv = {params.owtbuild, "run", input, "--plan", plan_path, "--tile",
                                   k.empty() ? std::string("$SLURM_ARRAY_TASK_ID") : k};
  if (params.threads > 0) argv.insert(argv.end(), {"--threads", std::to_string(params.threads)});
  argv.insert(argv.end(), params.run_flags.begin(), params.run_flags.end());
  argv.push_back("--quiet");
  return argv;
}

std::vector<int> run_tiles_local(const BatchParams& params, const std::string& input, const std::string& plan_path,
                                 const std::vector<int>& todo, int parallel) {
  std::vector<int> codes(todo.size(), 1);
  std::map<pid_t, std::size_t> running;
  std::size_t next = 0;
  parallel = std::max(1, parallel);
  while (next < todo.size() || !running.empty()) {
    while (next < todo.size() && int(running.size()) < parallel) {
      const pid_t pid = spawn(tile_command(params, input, plan_path, std::to_string(todo[next])), -1);
      if (pid < 0) {
        codes[next] = 127;
        log_warning("batch: cannot start " + params.owtbuild);
      } else {
        running[pid] = next;
      }
      ++next;
    }
    if (running.empty()) continue;
    // Only our own children are waited for (never waitpid(-1): the caller may have others).
    bool reaped = false;
    for (auto it = running.begin(); it != running.end();) {
      int status = 0;
      const pid_t r = ::waitpid(it->first, &status, WNOHANG);
      if (r == it->first || (r < 0 && errno != EINTR)) {
        codes[it->second] = r == it->first ? status_code(status) : 1;
        it = running.erase(it);
        reaped = true;
      } else {
        ++it;
      }
    }
    if (!reaped) ::usleep(50 * 1000);
  }
  return codes;
}

}  // namespace owt
