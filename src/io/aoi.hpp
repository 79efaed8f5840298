#pragma once
// The --aoi checks shared by the readers (src/io/production.cpp, src/io/threemx.cpp).
#include <array>
#include <string>

namespace owt::detail {

/// Throws UsageError unless the rectangle xmin,ymin,xmax,ymax is finite and non-empty.
void check_aoi(const std::array<double, 4>& a);
/// Throws the UsageError for an AOI that leaves no face of `input`.
[[noreturn]] void throw_empty_aoi(const std::array<double, 4>& a, const std::string& input);

}  // namespace owt::detail
