#include "bench/json.hpp"

#include <stdexcept>

namespace tern::bench {

std::string json_error_text(const nlohmann::json::exception& e) {
  const std::string what = e.what();
  const size_t end = what.find("] ");
  return what.rfind("[json.exception.", 0) == 0 && end != std::string::npos ? what.substr(end + 2) : what;
}

Json parse_json(std::string_view text) {
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte counts from 1; the parse error's own message also names line and column.
    const size_t offset = e.byte > 0 ? e.byte - 1 : 0;
    throw std::runtime_error("JSON: " + json_error_text(e) + " at offset " + std::to_string(offset));
  }
}

const Json* member(const Json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  const auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

std::string to_json_text(const Json& j) { return j.dump(2, ' ', false, Json::error_handler_t::replace); }

}  // namespace tern::bench
