// multipart/form-data: the rules are RFC 2046 section 5.1.1 (delimiters, preamble, epilogue,
// transport padding) and RFC 7578 (Content-Disposition form-data with a name per part).
#include "server/core/multipart.hpp"

#include <algorithm>
#include <cctype>
#include <optional>
#include <utility>

namespace agv {

namespace {

constexpr std::string_view kCrlf = "\r\n";

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

Problem malformed_at(std::size_t offset, std::string detail) {
  Problem p = Problem::of(Problem::Kind::malformed, std::move(detail));
  p.position = offset + 1;
  return p;
}

/// A header parameter list `type; k=v; k="v"`: the type, then the parameters in order. A quoted
/// value may hold ';' and backslash escapes. nullopt on an unterminated quote.
struct HeaderValue {
  std::string_view type;
  std::vector<std::pair<std::string, std::string>> params;
  const std::string* param(std::string_view key) const {
    for (const auto& [k, v] : params)
      if (iequals(k, key)) return &v;
    return nullptr;
  }
};

/// Reads one parameter value at `s[i]` (token or quoted string); advances `i`.
std::optional<std::string> read_value(std::string_view s, std::size_t& i) {
  std::string value;
  if (i < s.size() && s[i] == '"') {
    for (++i; i < s.size() && s[i] != '"'; ++i) {
      if (s[i] == '\\' && i + 1 < s.size()) ++i;
      value.push_back(s[i]);
    }
    if (i >= s.size()) return std::nullopt;
    ++i;  // the closing quote
    return value;
  }
  while (i < s.size() && s[i] != ';') value.push_back(s[i++]);
  return std::string(trim(value));
}

std::optional<HeaderValue> parse_header_value(std::string_view s) {
  HeaderValue out;
  std::size_t i = s.find(';');
  out.type = trim(s.substr(0, i));
  while (i < s.size()) {
    ++i;  // the ';'
    const std::size_t eq = s.find('=', i);
    if (eq == std::string_view::npos) break;  // a bare trailing ';' or flag: ignored
    std::string key(trim(s.substr(i, eq - i)));
    i = eq + 1;
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    std::optional<std::string> value = read_value(s, i);
    if (!value) return std::nullopt;
    out.params.emplace_back(std::move(key), std::move(*value));
    i = std::min(s.find(';', i), s.size());
  }
  return out;
}

/// The header block of one part, `[begin, end)` of `body`, into `part`.
Status read_part_headers(std::string_view body, std::size_t begin, std::size_t end,
                         FormPart& part) {
  bool disposition = false;
  for (std::size_t at = begin; at < end;) {
    const std::size_t eol = std::min(body.find(kCrlf, at), end);
    const std::string_view line = body.substr(at, eol - at);
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) return malformed_at(at, "a part header line has no ':'");
    const std::string_view field = trim(line.substr(0, colon));
    const std::string_view value = trim(line.substr(colon + 1));
    if (iequals(field, "content-type")) part.content_type = std::string(value);
    if (iequals(field, "content-disposition")) {
      const std::optional<HeaderValue> v = parse_header_value(value);
      if (!v) return malformed_at(at, "an unterminated quoted string in Content-Disposition");
      if (!iequals(v->type, "form-data"))
        return malformed_at(at, "a part's Content-Disposition is not form-data");
      const std::string* name = v->param("name");
      if (name == nullptr || name->empty())
        return malformed_at(at, "a part's Content-Disposition has no name");
      part.name = *name;
      if (const std::string* file = v->param("filename")) part.filename = *file;
      disposition = true;
    }
    at = eol + kCrlf.size();
  }
  if (!disposition) return malformed_at(begin, "a part has no Content-Disposition");
  return Ok{};
}

}  // namespace

Result<std::string> multipart_boundary(std::string_view content_type) {
  const std::optional<HeaderValue> v = parse_header_value(content_type);
  if (!v || !iequals(v->type, "multipart/form-data"))
    return Problem::of(Problem::Kind::bad_request, "the Content-Type is not multipart/form-data");
  const std::string* boundary = v->param("boundary");
  if (boundary == nullptr)
    return Problem::of(Problem::Kind::bad_request, "multipart/form-data without a boundary");
  if (boundary->empty() || boundary->size() > 70)
    return Problem::of(Problem::Kind::bad_request,
                       "the multipart boundary must be 1 to 70 characters (RFC 2046)");
  return *boundary;
}

Result<std::vector<FormPart>> parse_multipart(std::string_view body, std::string_view boundary,
                                              const MultipartLimits& limits) {
  const std::string dash = "--" + std::string(boundary);
  const std::string delimiter = std::string(kCrlf) + dash;
  std::size_t at = 0;
  if (body.substr(0, dash.size()) == dash) {
    at = dash.size();
  } else {
    const std::size_t first = body.find(delimiter);
    if (first == std::string_view::npos) return malformed_at(0, "no opening multipart boundary");
    at = first + delimiter.size();
  }
  std::vector<FormPart> parts;
  while (true) {
    if (body.substr(at, 2) == "--") return parts;  // the close delimiter: the epilogue follows
    while (at < body.size() && (body[at] == ' ' || body[at] == '\t')) ++at;
    if (body.substr(at, 2) != kCrlf)
      return malformed_at(at, "a boundary line does not end in CRLF");
    at += kCrlf.size();
    if (parts.size() == limits.max_parts)
      return malformed_at(at, "more than " + std::to_string(limits.max_parts) + " parts");
    // The header block ends at an empty line (immediately, for a part without headers).
    const std::size_t blank = body.substr(at, 2) == kCrlf ? at : body.find("\r\n\r\n", at);
    if (blank == std::string_view::npos || blank - at > limits.max_part_header_bytes)
      return malformed_at(at, "a part's header block is unterminated or over " +
                                  std::to_string(limits.max_part_header_bytes) + " bytes");
    FormPart part;
    if (Status s = read_part_headers(body, at, blank, part); !s.ok()) return s.problem();
    const std::size_t content = blank + (blank == at ? 2 : 4);
    const std::size_t next = body.find(delimiter, content);
    if (next == std::string_view::npos)
      return malformed_at(content, "part '" + part.name + "' is not closed by a boundary");
    part.data = body.substr(content, next - content);
    parts.push_back(std::move(part));
    at = next + delimiter.size();
  }
}

const FormPart* find_part(const std::vector<FormPart>& parts, std::string_view name) {
  for (const FormPart& p : parts)
    if (p.name == name) return &p;
  return nullptr;
}

}  // namespace agv
