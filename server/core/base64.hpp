#pragma once
// Base64 (RFC 4648): section 4 (standard alphabet, '=' padding) for payloads such as the
// occupancy grid's cells, section 5 (URL- and file-name-safe alphabet, no padding) for tokens
// that travel in URLs such as page tokens.
#include <optional>
#include <string>
#include <string_view>

namespace agv {

std::string base64_encode(std::string_view bytes);
/// nullopt unless `text` is whole quartets of the standard alphabet with padding only at the end.
std::optional<std::string> base64_decode(std::string_view text);

std::string base64url_encode(std::string_view bytes);
/// nullopt on a character outside the URL-safe alphabet (padding included).
std::optional<std::string> base64url_decode(std::string_view text);

}  // namespace agv
