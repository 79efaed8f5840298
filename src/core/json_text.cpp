// dump_json: JSON text with invalid UTF-8 replaced (see owt/json_text.hpp).
#include <owt/json_text.hpp>

namespace owt {

std::string dump_json(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace owt
