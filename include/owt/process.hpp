#pragma once
/// Process-level setup for the command-line tools.

namespace owt {

/// Page faults are expensive in virtual machines (the CI and developer machines are KVM guests:
/// 10-20 % of remesh and segment time went to first-touch faults of large arrays). glibc's malloc
/// can back its memory with transparent huge pages (2 MiB faults instead of 4 KiB), but only via
/// the GLIBC_TUNABLES environment variable read at process start. This re-executes the running
/// program (/proc/self/exe, same arguments) once with `glibc.malloc.hugetlb=1` appended to
/// GLIBC_TUNABLES. Returns normally, doing nothing, when the tunable is already present, when
/// OWT_NO_HUGEPAGES is set in the environment, or when the exec fails. Call it first in main().
void reexec_with_huge_page_malloc(char** argv);

}  // namespace owt
