// check_input_file / check_output_file: std::filesystem status queries and access(2), no I/O on
// the files themselves; is_sqlite_file reads the first 16 bytes.
#include "server/core/file_paths.hpp"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace agv {

namespace fs = std::filesystem;

namespace {
Problem path_problem(const std::string& path, const std::string& why) {
  return Problem::of(Problem::Kind::bad_request, path + " " + why);
}
}  // namespace

Status check_input_file(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return path_problem(path, "does not exist");
  if (fs::is_directory(st)) return path_problem(path, "is a directory, not a file");
  if (!fs::is_regular_file(st) && !fs::is_fifo(st) && !fs::is_character_file(st))
    return path_problem(path, "is not a regular file");
  if (::access(path.c_str(), R_OK) != 0) return path_problem(path, "is not readable");
  return Ok{};
}

Status check_output_file(const std::string& path) {
  if (path.empty()) return path_problem("\"\"", "is not a file name");
  std::error_code ec;
  if (fs::is_directory(path, ec)) return path_problem(path, "is a directory, not a file");
  fs::path folder = fs::path(path).parent_path();
  if (folder.empty()) folder = ".";
  if (!fs::is_directory(folder, ec))
    return path_problem(path,
                        "cannot be written: the folder " + folder.string() + " does not exist");
  if (::access(folder.c_str(), W_OK) != 0)
    return path_problem(path,
                        "cannot be written: the folder " + folder.string() + " is not writable");
  return Ok{};
}

bool is_sqlite_file(const std::string& path) {
  static constexpr char kHeader[] = "SQLite format 3";  // and its NUL
  char head[sizeof kHeader] = {};
  std::ifstream in(path, std::ios::binary);
  return in.read(head, sizeof head) && std::equal(head, head + sizeof head, kHeader);
}

}  // namespace agv
