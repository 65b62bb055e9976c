// Embedded-target numbers in the bench report: read from what tools/embedded.sh
// writes (or a JSON file of rows) and shown as Markdown tables.
#pragma once

#include <string>
#include <string_view>

#include "bench/json.hpp"

namespace tern::bench {

// The embedded numbers as Markdown tables. Accepted shapes: an array of flat objects
// (one table); an object with such an array under "rows" (optional "title",
// "command", "note" shown above it); an object with "tables": [such objects].
// Empty when there are no rows.
std::string embedded_markdown(const Json& embedded);

// Records "KIND key=value key=value ..." (what tools/embedded.sh writes to
// DIR/results.txt; an "@result " before KIND, as the images print them, is accepted),
// one table per KIND in first-seen order: {"tables": [{"title", "rows"}]}. Values
// that parse as numbers become numbers. Lines that are not such records are ignored.
Json parse_result_lines(std::string_view text);

// Reads embedded numbers from FILE (.json: JSON; otherwise @result lines) or from a
// folder (its bench.json, else its results.txt). *source gets the file read; a
// null Json and "" when there is none. Throws std::runtime_error for an unreadable file.
Json read_embedded(const std::string& path, std::string* source);

}  // namespace tern::bench
