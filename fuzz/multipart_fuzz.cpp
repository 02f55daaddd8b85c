// libFuzzer target: arbitrary bytes into the multipart/form-data reader (server/core/multipart.hpp,
// what PUT /maps/{name} reads a form upload with). The first line (up to the first '\n') is the
// Content-Type, the rest the body. Checked: it never throws; every part it returns has a name and
// data lying inside the body; a refusal has a detail, and a malformed body a position inside it.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "server/core/multipart.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  const std::size_t eol = all.find('\n');
  const std::string_view content_type = all.substr(0, eol);
  const std::string_view body = eol == std::string_view::npos ? "" : all.substr(eol + 1);
  const auto boundary = agv::multipart_boundary(content_type);
  if (!boundary.ok()) {
    if (boundary.problem().detail.empty()) std::abort();
    return 0;
  }
  const auto parts = agv::parse_multipart(body, boundary.value(), {.max_parts = 8});
  if (!parts.ok()) {
    const agv::Problem& p = parts.problem();
    if (p.detail.empty() || p.position == 0 || p.position > body.size() + 1) std::abort();
    return 0;
  }
  if (parts.value().size() > 8) std::abort();
  for (const agv::FormPart& part : parts.value()) {
    if (part.name.empty()) std::abort();
    if (part.data.data() < body.data() ||
        part.data.data() + part.data.size() > body.data() + body.size())
      std::abort();
  }
  return 0;
}
