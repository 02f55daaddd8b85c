#pragma once
// A bound on the nesting of JSON documents, checked before they are parsed: a parser that
// recurses (or reports errors) per level turns a small document of deeply nested brackets into
// seconds of CPU or a stack overflow. One pass over the text, brackets inside strings ignored.
#include <string_view>

namespace agv {

/// True when the text's arrays and objects nest deeper than `max_depth` (a scalar has depth 0,
/// `[]` depth 1). Malformed text is the parser's to judge; this only counts brackets.
bool json_nesting_exceeds(std::string_view text, int max_depth);

}  // namespace agv
