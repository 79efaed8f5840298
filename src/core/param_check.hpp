#pragma once
/// Per-field parameter checks for the stages' parameter structs (internal to libowt): each
/// failed check throws owt::UsageError "<stage>: <field> must be <rule> (got <value>)", so the
/// user sees which field is wrong, its value and the allowed range.
#include <owt/error.hpp>

#include <sstream>
#include <string>

namespace owt::param_check {

/// `v` as a message shows it: up to 6 significant digits ("0", "-1", "0.15", "1e-06", "nan").
inline std::string shown(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
inline std::string shown(long long v) { return std::to_string(v); }

/// Throws UsageError "<stage>: <field> must be <rule> (got <value>)" unless `ok`.
inline void require(bool ok, const char* stage, const char* field, const char* rule, double value) {
  if (!ok) throw UsageError(std::string(stage) + ": " + field + " must be " + rule + " (got " + shown(value) + ")");
}
inline void require(bool ok, const char* stage, const char* field, const char* rule, int value) {
  if (!ok)
    throw UsageError(std::string(stage) + ": " + field + " must be " + rule + " (got " + shown((long long)value) + ")");
}

}  // namespace owt::param_check
