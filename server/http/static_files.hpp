#pragma once
// Static files of the web root: URL target → file, refusing anything outside the root, and the
// response to a request for one (the placeholder page when no dashboard is installed).
#include <string>
#include <string_view>

namespace agv {

struct ApiResponse;

struct StaticLookup {
  int status = 404;  ///< 200: `path` is a regular file inside the root; else 400/403/404
  std::string path;  ///< canonical file path
  std::string content_type;
};

/// Decodes %xx, strips the query and fragment, refuses ".." segments, NUL and backslashes, maps a
/// directory to its index.html, resolves symlinks (std::filesystem::canonical) and refuses a
/// result outside the canonical root.
StaticLookup resolve_static(const std::string& root, std::string_view target);
/// MIME type by extension (lower-cased); application/octet-stream when unknown.
std::string mime_type(std::string_view path);

/// The response to `method` `target` outside /api/: the file under `web_root` (none when it is
/// ""), the built-in placeholder page at / or /index.html when there is no such file, or a
/// problem: 405 for a method other than GET and HEAD, else 400, 403 or 404.
ApiResponse static_response(const std::string& web_root, std::string_view method,
                            const std::string& target);

}  // namespace agv
