#pragma once
/// JSON text that never fails on file names: paths on Linux are bytes, not UTF-8.
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

namespace owt {

/// `j.dump(indent)`, except that bytes of strings that are not valid UTF-8 (a folder or texture
/// name in Latin-1, say) are written as U+FFFD (the replacement character) instead of throwing
/// nlohmann's type_error 316. Valid UTF-8 is unchanged. Use it for every JSON the tools write.
std::string dump_json(const nlohmann::json& j, int indent = -1);

/// A measure as JSON: the number, or null when it is not finite (no measurement; JSON has no NaN).
inline nlohmann::json json_number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace owt
