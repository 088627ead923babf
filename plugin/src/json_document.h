#pragma once
// Scenario text -> JSON document: rejects text that is not UTF-8 JSON, duplicate keys and
// nesting deeper than a scenario needs, and says where a syntax error is as a JSON path and a
// line and column.
#include "json_fields.h"

#include <string>

namespace formations::scenario::detail {

/// Parses `text` (of `fileName`); throws ScenarioError naming the file, the JSON path and what
/// is wrong.
Json parseDocument(const std::string& text, const std::string& fileName);

}  // namespace formations::scenario::detail
