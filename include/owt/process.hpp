#pragma once
/// Process-level setup for the command-line tools.
#include <functional>
#include <string>

namespace owt {

/// Page faults are expensive in virtual machines (the CI and developer machines are KVM guests:
/// 10-20 % of remesh and segment time went to first-touch faults of large arrays). glibc's malloc
/// can back its memory with transparent huge pages (2 MiB faults instead of 4 KiB), but only via
/// the GLIBC_TUNABLES environment variable read at process start. This re-executes the running
/// program (/proc/self/exe, same arguments) once with `glibc.malloc.hugetlb=1` appended to
/// GLIBC_TUNABLES. Returns normally, doing nothing, when the tunable is already present, when
/// OWT_NO_HUGEPAGES is set in the environment, or when the exec fails. Call it first in main().
void reexec_with_huge_page_malloc(char** argv);

/// Makes SIGINT, SIGTERM and SIGHUP remove every path registered with register_cleanup (files
/// or whole folders: the staging of an unfinished output) before the process dies of the signal.
/// The signals are blocked in every thread and taken by one watcher thread (sigwait), so the
/// removal runs in a normal thread, not in a signal handler. Call it in main() before any other
/// thread is started. Also installs a std::terminate handler that prints an escaping exception
/// as one line "owtbuild: error: <what>" and exits with 1 instead of aborting.
void install_signal_cleanup();

/// Adds / removes a path to delete (recursively) when the process is interrupted.
void register_cleanup(const std::string& path);
void unregister_cleanup(const std::string& path);

/// Runs `fn` while the interrupt watcher cannot remove anything (it waits): for the few renames
/// that move a staged output into place, which must not be torn apart by a cleanup.
void without_interrupt_cleanup(const std::function<void()>& fn);

/// True when a process with this id exists (kill(pid, 0)).
bool process_alive(long pid);

}  // namespace owt
