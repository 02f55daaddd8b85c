#pragma once
// Helpers of the site map tests: images made in memory (PGM by hand, PNG and BMP by
// stb_image_write), a map_server YAML text with any key changed or left out, and a scratch
// folder removed at the end of the test.
#include <stb_image_write.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sim/site_map.hpp"

namespace agv::test {

using Bytes = std::vector<std::uint8_t>;

/// A binary PGM (P5) of the grey values `rows` (row 0 = the image's top row).
inline Bytes pgm(const std::vector<std::vector<std::uint8_t>>& rows) {
  const std::string header = "P5\n# made by a test\n" + std::to_string(rows.at(0).size()) + " " +
                             std::to_string(rows.size()) + "\n255\n";
  Bytes out(header.begin(), header.end());
  for (const auto& row : rows) out.insert(out.end(), row.begin(), row.end());
  return out;
}

inline void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<Bytes*>(context);
  const auto* p = static_cast<const std::uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}

/// A PNG of w × h pixels of `channels` interleaved channels (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA).
inline Bytes png(int w, int h, int channels, const Bytes& pixels) {
  Bytes out;
  stbi_write_png_to_func(append_bytes, &out, w, h, channels, pixels.data(), w * channels);
  return out;
}

/// A BMP (24-bit, or 32-bit with alpha) of w × h pixels.
inline Bytes bmp(int w, int h, int channels, const Bytes& pixels) {
  Bytes out;
  stbi_write_bmp_to_func(append_bytes, &out, w, h, channels, pixels.data());
  return out;
}

/// map_server YAML text: the defaults below with `changes` applied; a change to "" removes the
/// key.
inline std::string map_yaml(const std::map<std::string, std::string>& changes = {}) {
  std::map<std::string, std::string> keys = {
      {"image", "map.pgm"}, {"resolution", "0.5"},       {"origin", "[0.0, 0.0, 0.0]"},
      {"negate", "0"},      {"occupied_thresh", "0.65"}, {"free_thresh", "0.25"}};
  for (const auto& [k, v] : changes) keys[k] = v;
  std::string text;
  for (const auto& [k, v] : keys) {
    if (!v.empty()) text += k + ": " + v + "\n";
  }
  return text;
}

inline MapResult<SiteMap> parse(const std::string& yaml, const Bytes& image) {
  return parse_site_map(yaml, image);
}

/// A fresh folder under the temporary directory, removed with the object.
struct ScratchDir {
  std::filesystem::path path;
  ScratchDir() {
    std::random_device rd;
    path = std::filesystem::temp_directory_path() /
           ("agv-map-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  std::filesystem::path write(const std::string& name, std::span<const std::uint8_t> bytes) const {
    const auto p = path / name;
    std::ofstream(p, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
    return p;
  }
  std::filesystem::path write(const std::string& name, std::string_view text) const {
    return write(name, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  }
};

}  // namespace agv::test
