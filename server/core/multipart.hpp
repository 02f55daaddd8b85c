#pragma once
// multipart/form-data bodies (RFC 7578 over RFC 2046 section 5.1): the boundary from the
// Content-Type, and the parts of a body as views into it. Written here rather than taken from a
// library: Debian 12 packages none that parses form data without a whole web framework, and the
// subset a map upload needs is small (no nested multipart, no Content-Transfer-Encoding, which
// RFC 7578 section 4.7 deprecates). Every refusal is a `malformed` Problem with the 1-based byte
// where reading stopped; nothing here throws. Fuzzed by fuzz/multipart_fuzz.cpp.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "server/core/result.hpp"

namespace agv {

/// Limits of one form body (refusals beyond them, never an allocation they would allow).
struct MultipartLimits {
  std::size_t max_parts = 16;                ///< a map upload has two
  std::size_t max_part_header_bytes = 8192;  ///< the header block of one part
};

struct FormPart {
  std::string name;          ///< Content-Disposition `name` (required)
  std::string filename;      ///< Content-Disposition `filename`, "" when absent
  std::string content_type;  ///< the part's Content-Type, "" when absent (text/plain)
  std::string_view data;     ///< the part's bytes, a view into the parsed body
};

/// The `boundary` parameter of a `multipart/form-data` Content-Type (quoted or not), or a
/// bad_request Problem naming what is wrong (another media type, no boundary, a boundary that is
/// not 1 to 70 characters).
Result<std::string> multipart_boundary(std::string_view content_type);

/// The parts of `body`, in order. The preamble and the epilogue are ignored; a missing opening
/// or closing delimiter, a part without Content-Disposition `form-data` and a name, an over-long
/// header block or too many parts are `malformed` with the position.
Result<std::vector<FormPart>> parse_multipart(std::string_view body, std::string_view boundary,
                                              const MultipartLimits& limits = {});

/// The part named `name`, or nullptr.
const FormPart* find_part(const std::vector<FormPart>& parts, std::string_view name);

}  // namespace agv
