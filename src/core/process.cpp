/// reexec_with_huge_page_malloc: see owt/process.hpp.
#include <owt/process.hpp>

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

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

}  // namespace owt
