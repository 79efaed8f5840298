#pragma once
/// Errors reported to the user as one line "file: problem" with exit code 1.
#include <stdexcept>
#include <string>

namespace owt {

/// Bad input: a file that cannot be read, parsed or trusted. what() = "<file>: <problem>".
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, const std::string& problem)
      : std::runtime_error(file.empty() ? problem : file + ": " + problem), file_(file), problem_(problem) {}
  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_, problem_;
};

/// Bad usage or parameters (e.g. empty AOI, voxel size too small for the memory budget).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace owt
