#include "server/http/static_files.hpp"

// Static files of the web root (see static_files.hpp).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "server/api/api.hpp"

namespace agv {

namespace fs = std::filesystem;

std::string mime_type(std::string_view path) {
  const std::size_t dot = path.rfind('.');
  std::string ext =
      dot == std::string_view::npos ? std::string() : std::string(path.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == "html" || ext == "htm") return "text/html; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "json" || ext == "map") return "application/json";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "gif") return "image/gif";
  if (ext == "ico") return "image/x-icon";
  if (ext == "webp") return "image/webp";
  if (ext == "wasm") return "application/wasm";
  if (ext == "txt" || ext == "md") return "text/plain; charset=utf-8";
  if (ext == "csv") return "text/csv; charset=utf-8";
  if (ext == "woff2") return "font/woff2";
  if (ext == "woff") return "font/woff";
  return "application/octet-stream";
}

StaticLookup resolve_static(const std::string& root, std::string_view target) {
  StaticLookup out;
  std::string_view raw = target.substr(0, std::min(target.find('?'), target.find('#')));
  auto decoded = percent_decode(raw, false);
  if (!decoded || decoded->empty() || decoded->front() != '/' ||
      decoded->find('\\') != std::string::npos) {
    out.status = 400;
    return out;
  }
  fs::path rel;
  std::size_t i = 1;
  while (i <= decoded->size()) {
    std::size_t j = decoded->find('/', i);
    if (j == std::string::npos) j = decoded->size();
    const std::string seg = decoded->substr(i, j - i);
    i = j + 1;
    if (seg.empty() || seg == ".") continue;
    if (seg == "..") {
      out.status = 403;
      return out;
    }
    rel /= seg;
  }
  std::error_code ec;
  const fs::path croot = fs::canonical(root, ec);
  if (ec) return out;
  fs::path candidate = croot / rel;
  if (fs::is_directory(candidate, ec)) candidate /= "index.html";
  const fs::path real = fs::canonical(candidate, ec);
  if (ec) return out;  // missing (or a dangling symlink)
  // Inside the root: the root's components are a prefix of the file's.
  auto r = croot.begin();
  auto p = real.begin();
  for (; r != croot.end(); ++r, ++p) {
    if (p == real.end() || *r != *p) {
      out.status = 403;
      return out;
    }
  }
  if (!fs::is_regular_file(real, ec)) return out;
  out.status = 200;
  out.path = real.string();
  out.content_type = mime_type(out.path);
  return out;
}

namespace {

const char* kPlaceholder =
    "<!doctype html><html><head><meta charset=\"utf-8\"><title>agv-station</title></head><body>"
    "<h1>agv-station</h1><p>The dashboard (web/) is not installed. The REST API is under "
    "<a href=\"/api/v1/health\">/api/v1</a> (<a href=\"/api/v1/openapi.json\">OpenAPI</a>); the "
    "live "
    "stream is the WebSocket at /api/v1/stream.</p></body></html>";

}  // namespace

ApiResponse static_response(const std::string& web_root, std::string_view method,
                            const std::string& target) {
  if (method != "GET" && method != "HEAD") {
    ApiResponse r = problem_response(405, "Method Not Allowed", "static files are GET/HEAD only");
    r.headers.emplace_back("Allow", "GET, HEAD");
    return r;
  }
  StaticLookup f = web_root.empty() ? StaticLookup{} : resolve_static(web_root, target);
  const std::string path = target.substr(0, target.find('?'));
  if (f.status == 404 && (path == "/" || path == "/index.html")) {
    ApiResponse r;
    r.headers.emplace_back("Content-Type", "text/html; charset=utf-8");
    r.body = kPlaceholder;
    return r;
  }
  if (f.status != 200) {
    return problem_response(f.status,
                            f.status == 403   ? "Forbidden"
                            : f.status == 400 ? "Bad Request"
                                              : "Not Found",
                            f.status == 403 ? "outside the web root" : "no such file");
  }
  std::ifstream in(f.path, std::ios::binary);
  ApiResponse r;
  r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  r.headers.emplace_back("Content-Type", f.content_type);
  r.headers.emplace_back("X-Content-Type-Options", "nosniff");
  return r;
}

}  // namespace agv
