// JSON in `tern bench`: nlohmann's ordered_json, so that members print in the order
// they were set, and a reader whose errors are std::runtime_error with an offset.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace tern::bench {

using Json = nlohmann::ordered_json;

// Throws std::runtime_error("JSON: <what> at offset N") for malformed text.
Json parse_json(std::string_view text);

// The member `key` of an object; null when j is not an object or has no such member.
const Json* member(const Json& j, const std::string& key);

// nlohmann's message without its "[json.exception.<kind>.<id>] " prefix.
std::string json_error_text(const nlohmann::json::exception& e);

// Indented, members in order; bytes that are not UTF-8 (a tool's output cut short)
// printed as U+FFFD instead of failing.
std::string to_json_text(const Json& j);

}  // namespace tern::bench
