// decode_map_image: ROS map_server's pixel rule (pixel_rule, fill_cells; docs/maps.md) applied
// to an image decoded by stb_image, the image's top row becoming the map's highest row, and the
// resampling of a rotated map (origin yaw != 0) into the world-aligned grid.
#include <stb_image.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "sim/site_map.hpp"

namespace agv {
namespace {

/// The largest channel sum of a pixel: four channels of 255.
constexpr int kMaxChannelSum = 4 * 255;

/// What a pixel becomes, by the sum of its averaged channels (see pixel_rule).
struct PixelRule {
  std::array<SiteCell, kMaxChannelSum + 1> state{};
  std::array<std::uint8_t, kMaxChannelSum + 1> value{};
};

/// map_server's rule for a pixel whose `averaged` channels sum to s: shade = s / averaged / 255,
/// occupancy p = 1 − shade (shade when negate). trinary: occupied if p > occupied_thresh, free if
/// p < free_thresh, else unknown. scale: the same, the cells between keep
/// rint((p − free) / (occupied − free) · 100) as their percentage. raw: value = rint(shade · 255),
/// the pixel itself, never negated; 0..100 is an occupancy percentage thresholded like p, above
/// 100 is unknown.
PixelRule pixel_rule(const MapMetadata& meta, int averaged) {
  PixelRule rule;
  const auto classify = [&](double p) {
    if (p > meta.occupied_thresh) return SiteCell::occupied;
    if (p < meta.free_thresh) return SiteCell::free;
    return SiteCell::unknown;
  };
  for (int s = 0; s <= kMaxChannelSum; ++s) {
    const double shade = static_cast<double>(s) / averaged / 255.0;
    const double p = meta.negate ? shade : 1.0 - shade;
    if (meta.mode == MapMode::raw) {
      const auto v = static_cast<std::uint8_t>(std::min(255.0, std::rint(shade * 255.0)));
      rule.value[s] = v;
      rule.state[s] = v > 100 ? SiteCell::unknown : classify(v / 100.0);
      continue;
    }
    rule.state[s] = classify(p);
    if (rule.state[s] == SiteCell::occupied) {
      rule.value[s] = 100;
    } else if (rule.state[s] == SiteCell::free) {
      rule.value[s] = 0;
    } else {
      const double f = (p - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh);
      rule.value[s] = static_cast<std::uint8_t>(std::clamp(std::rint(f * 100.0), 0.0, 100.0));
    }
  }
  return rule;
}

struct StbFree {
  void operator()(stbi_uc* p) const { stbi_image_free(p); }
};

struct DecodedImage {
  std::unique_ptr<stbi_uc, StbFree> pixels;
  int width = 0, height = 0, channels = 0;
};

/// Binary PGM/PPM (P5/P6) whose pixel data is shorter than its header says: stb_image would
/// decode it with the missing pixels undefined. Returns the shortfall's message, if any.
std::optional<std::string> truncated_pnm(std::span<const std::uint8_t> bytes, int w, int h,
                                         int channels) {
  if (bytes.size() < 2 || bytes[0] != 'P' || (bytes[1] != '5' && bytes[1] != '6')) {
    return std::nullopt;
  }
  // The header is "P5", width, height, maxval, each after white space and # comments, then one
  // white-space byte before the pixels.
  std::size_t i = 2;
  long maxval = 0;
  for (int field = 0; field < 3; ++field) {
    while (i < bytes.size() && (std::isspace(bytes[i]) || bytes[i] == '#')) {
      if (bytes[i] == '#') {
        while (i < bytes.size() && bytes[i] != '\n') ++i;
      } else {
        ++i;
      }
    }
    long number = 0;
    while (i < bytes.size() && std::isdigit(bytes[i])) number = number * 10 + (bytes[i++] - '0');
    maxval = number;
  }
  ++i;
  const std::size_t need = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) *
                           static_cast<std::size_t>(channels) * (maxval > 255 ? 2U : 1U);
  if (i <= bytes.size() && bytes.size() - i >= need) return std::nullopt;
  return "the image's pixel data is truncated (" + std::to_string(need) + " bytes expected)";
}

MapResult<DecodedImage> decode(std::span<const std::uint8_t> bytes) {
  if (bytes.empty()) return MapError{"/image", "the image is empty (0 bytes)"};
  // stb_image takes an int length; an image within the cell limit is far smaller.
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return MapError{"/image", "the image file is larger than 2 GiB"};
  }
  const int length = static_cast<int>(bytes.size());
  DecodedImage img;
  if (stbi_info_from_memory(bytes.data(), length, &img.width, &img.height, &img.channels) == 0) {
    return MapError{"/image", std::string("not an image of a known format (PGM, PPM, PNG, BMP): ") +
                                  stbi_failure_reason()};
  }
  if (img.width <= 0 || img.height <= 0) {
    return MapError{"/image", "the image is empty (" + std::to_string(img.width) + " × " +
                                  std::to_string(img.height) + " pixels)"};
  }
  const std::size_t cells =
      static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height);
  if (cells > kMaxMapCells) {
    return MapError{"/image", "the image has " + std::to_string(img.width) + " × " +
                                  std::to_string(img.height) + " pixels, more than the limit of " +
                                  std::to_string(kMaxMapCells) + " cells"};
  }
  if (std::optional<std::string> t = truncated_pnm(bytes, img.width, img.height, img.channels)) {
    return MapError{"/image", std::move(*t)};
  }
  int w = 0, h = 0, c = 0;
  img.pixels.reset(stbi_load_from_memory(bytes.data(), length, &w, &h, &c, 0));
  if (!img.pixels || w != img.width || h != img.height) {
    const char* reason = img.pixels ? "size changed" : stbi_failure_reason();
    return MapError{"/image", std::string("the image could not be decoded: ") + reason};
  }
  return img;
}

/// Fills map.cells (and map.values unless trinary; both sized already) from the image, image row 0
/// becoming the map's top row. Colour channels are averaged (a grey pixel counts as three equal
/// channels, as map_server's ImageMagick sees it); the alpha channel joins the average in trinary
/// mode, and makes any cell not fully opaque unknown in scale mode.
void fill_cells(const MapMetadata& meta, const DecodedImage& img, SiteMap& map) {
  const bool has_alpha = img.channels == 2 || img.channels == 4;
  const bool alpha_averaged = has_alpha && meta.mode == MapMode::trinary;
  const bool alpha_unknown = has_alpha && meta.mode == MapMode::scale;
  const PixelRule rule = pixel_rule(meta, alpha_averaged ? 4 : 3);
  const bool keep_values = meta.mode != MapMode::trinary;
  const int colour = img.channels >= 3 ? 3 : 1;
  for (int row = 0; row < img.height; ++row) {
    const stbi_uc* px = img.pixels.get() + static_cast<std::size_t>(row) * img.width * img.channels;
    const std::size_t out = map.index(0, img.height - 1 - row);
    for (int x = 0; x < img.width; ++x, px += img.channels) {
      int sum = colour == 3 ? px[0] + px[1] + px[2] : 3 * px[0];
      if (alpha_averaged) sum += px[colour];
      if (alpha_unknown && px[colour] != 255) {
        map.cells[out + x] = SiteCell::unknown;
        map.values[out + x] = kNoMapValue;
        continue;
      }
      map.cells[out + x] = rule.state[sum];
      if (keep_values) map.values[out + x] = rule.value[sum];
    }
  }
}

/// The map rotated by yaw about its origin corner, resampled into the world-aligned grid that
/// covers it at the same resolution: each new cell takes the source cell under its centre, and
/// the cells outside the source are unknown.
MapResult<SiteMap> resample_rotated(const SiteMap& src, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double w = src.width * src.resolution_m, h = src.height * src.resolution_m;
  double min_x = 0, max_x = 0, min_y = 0, max_y = 0;
  for (const auto& [u, v] : {std::pair{w, 0.0}, std::pair{0.0, h}, std::pair{w, h}}) {
    const double x = c * u - s * v, y = s * u + c * v;
    min_x = std::min(min_x, x);
    max_x = std::max(max_x, x);
    min_y = std::min(min_y, y);
    max_y = std::max(max_y, y);
  }
  // The grid may leave out up to 1/100 of a cell along an edge, so that a quarter turn written
  // with a few digits (1.5708) does not grow the grid by a sliver.
  const double nx = std::ceil((max_x - min_x) / src.resolution_m - 0.01);
  const double ny = std::ceil((max_y - min_y) / src.resolution_m - 0.01);
  if (nx * ny > static_cast<double>(kMaxMapCells)) {
    return MapError{"/origin",
                    "the rotated map needs " + std::to_string(static_cast<long long>(nx * ny)) +
                        " cells, more than the limit of " + std::to_string(kMaxMapCells)};
  }
  SiteMap out = blank_site_map(src.resolution_m, src.origin_x_m + min_x, src.origin_y_m + min_y,
                               static_cast<int>(nx), static_cast<int>(ny), src.mode);
  for (int iy = 0; iy < out.height; ++iy) {
    const double dy = min_y + (iy + 0.5) * src.resolution_m;
    for (int ix = 0; ix < out.width; ++ix) {
      const double dx = min_x + (ix + 0.5) * src.resolution_m;
      // Rotate back by −yaw into the source image's frame, in cells.
      const double u = (c * dx + s * dy) / src.resolution_m;
      const double v = (-s * dx + c * dy) / src.resolution_m;
      if (!(u >= 0.0 && v >= 0.0 && u < src.width && v < src.height)) continue;
      const std::size_t from = src.index(static_cast<int>(u), static_cast<int>(v));
      out.cells[out.index(ix, iy)] = src.cells[from];
      if (!src.values.empty()) out.values[out.index(ix, iy)] = src.values[from];
    }
  }
  return out;
}

}  // namespace

MapResult<SiteMap> decode_map_image(const MapMetadata& meta, std::span<const std::uint8_t> image) {
  MapResult<DecodedImage> img = decode(image);
  if (!img.ok()) return img.error();
  SiteMap map = blank_site_map(meta.resolution_m, meta.origin_x_m, meta.origin_y_m,
                               img.value().width, img.value().height, meta.mode);
  fill_cells(meta, img.value(), map);
  if (meta.origin_yaw_rad == 0.0) return map;
  return resample_rotated(map, meta.origin_yaw_rad);
}

}  // namespace agv
