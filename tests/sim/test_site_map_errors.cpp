// Every way a map_server map can be wrong, each answered by a MapError naming the field: missing
// files, images that are not images, cannot be decoded, are empty or too large, YAML that does
// not parse, and every key missing or out of its range.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "sim/site_map.hpp"
#include "tests/sim/site_map_fixture.hpp"

namespace agv {
namespace {

using test::Bytes;
using test::map_yaml;
using test::parse;
using test::pgm;

const Bytes& one_pixel() {
  static const Bytes b = pgm({{0}});
  return b;
}

/// The MapError of parsing `yaml` with a valid one-pixel image, or a failure when it parses.
MapError error_of(const std::string& yaml, const Bytes& image = one_pixel()) {
  const MapResult<SiteMap> r = parse(yaml, image);
  EXPECT_FALSE(r.ok()) << yaml;
  return r.ok() ? MapError{"(parsed)", ""} : r.error();
}

TEST(SiteMapErrors, MissingFiles) {
  const test::ScratchDir dir;
  const MapResult<SiteMap> no_yaml = load_site_map(dir.path / "none.yaml");
  ASSERT_FALSE(no_yaml.ok());
  EXPECT_EQ(no_yaml.error().field, "");
  EXPECT_NE(no_yaml.error().message.find("no file at"), std::string::npos);
  const MapResult<SiteMap> no_image = load_site_map(dir.write("m.yaml", map_yaml()));
  ASSERT_FALSE(no_image.ok());
  EXPECT_EQ(no_image.error().field, "/image");
  EXPECT_NE(no_image.error().message.find("map.pgm"), std::string::npos);
  // A folder is not a file.
  std::filesystem::create_directories(dir.path / "map.pgm");
  EXPECT_EQ(load_site_map(dir.path / "m.yaml").error().field, "/image");
}

TEST(SiteMapErrors, NotAnImage) {
  const std::string text = "this is not an image";
  const MapError e = error_of(map_yaml(), Bytes(text.begin(), text.end()));
  EXPECT_EQ(e.field, "/image");
  EXPECT_NE(e.message.find("not an image"), std::string::npos) << e.message;
}

TEST(SiteMapErrors, ImageThatCannotBeDecoded) {
  // A PNG cut in its compressed data: the header reads, the pixels do not.
  Bytes cut = test::png(64, 64, 1, Bytes(64 * 64, 7));
  cut.resize(cut.size() / 2);
  MapError e = error_of(map_yaml(), cut);
  EXPECT_EQ(e.field, "/image");
  EXPECT_NE(e.message.find("could not be decoded"), std::string::npos) << e.message;
  // A PGM with fewer pixels than its header says.
  Bytes short_pgm = pgm({{1, 2, 3}, {4, 5, 6}});
  short_pgm.pop_back();
  e = error_of(map_yaml(), short_pgm);
  EXPECT_EQ(e.field, "/image");
  EXPECT_NE(e.message.find("truncated"), std::string::npos) << e.message;
}

TEST(SiteMapErrors, EmptyImage) {
  EXPECT_EQ(error_of(map_yaml(), {}), (MapError{"/image", "the image is empty (0 bytes)"}));
  const std::string zero = "P5\n0 0\n255\n";
  const MapError e = error_of(map_yaml(), Bytes(zero.begin(), zero.end()));
  EXPECT_EQ(e.field, "/image");
  EXPECT_NE(e.message.find("empty"), std::string::npos) << e.message;
}

TEST(SiteMapErrors, ImageOverTheCellLimitIsRefusedBeforeDecoding) {
  // 20000 × 10000 = 200 M pixels in the header and no pixel data at all.
  const std::string header = "P5\n20000 10000\n255\n";
  const MapError e = error_of(map_yaml(), Bytes(header.begin(), header.end()));
  EXPECT_EQ(e.field, "/image");
  EXPECT_NE(e.message.find("more than the limit of 100000000 cells"), std::string::npos)
      << e.message;
}

TEST(SiteMapErrors, RotationOverTheCellLimit) {
  // 100000 × 1 pixels turned 45° need a 70711 × 70711 grid: 5 G cells.
  const MapError e = error_of(map_yaml({{"origin", "[0, 0, 0.785398]"}}),
                              pgm({std::vector<std::uint8_t>(100000, 255)}));
  EXPECT_EQ(e.field, "/origin");
  EXPECT_NE(e.message.find("more than the limit of 100000000"), std::string::npos) << e.message;
}

TEST(SiteMapErrors, YamlSyntax) {
  const MapError e = error_of("image: map.pgm\nresolution: [0.05\n");
  EXPECT_EQ(e.field, "");
  EXPECT_NE(e.message.find("does not parse (line"), std::string::npos) << e.message;
  EXPECT_EQ(error_of("just a string").field, "");
  EXPECT_EQ(error_of("").field, "");
}

TEST(SiteMapErrors, EachRequiredKeyMissing) {
  for (const char* key :
       {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}) {
    EXPECT_EQ(error_of(map_yaml({{key, ""}})),
              (MapError{std::string("/") + key, std::string("the key ") + key + " is missing"}));
  }
}

struct BadValue {
  const char* key;
  const char* value;
};

TEST(SiteMapErrors, EachValueOutOfRange) {
  const BadValue cases[] = {{"image", "''"},
                            {"image", "[a, b]"},
                            {"resolution", "0"},
                            {"resolution", "-0.05"},
                            {"resolution", ".nan"},
                            {"resolution", ".inf"},
                            {"resolution", "fine"},
                            {"origin", "[1.0, 2.0]"},
                            {"origin", "[1, 2, 3, 4]"},
                            {"origin", "[1, .nan, 0]"},
                            {"origin", "[1, 2, x]"},
                            {"origin", "3"},
                            {"negate", "2"},
                            {"negate", "-1"},
                            {"negate", "maybe"},
                            {"occupied_thresh", "1.5"},
                            {"occupied_thresh", "-0.1"},
                            {"occupied_thresh", ".nan"},
                            {"free_thresh", "-0.01"},
                            {"free_thresh", "x"},
                            {"mode", "fancy"},
                            {"mode", "[trinary]"}};
  for (const BadValue& c : cases) {
    const MapError e = error_of(map_yaml({{c.key, c.value}}));
    EXPECT_EQ(e.field, std::string("/") + c.key) << c.key << ": " << c.value;
    EXPECT_NE(e.message.find(c.key), std::string::npos) << e.message;
  }
}

TEST(SiteMapErrors, FreeThresholdHasToBeBelowOccupied) {
  for (const char* free : {"0.65", "0.7"}) {
    const MapError e = error_of(map_yaml({{"free_thresh", free}}));
    EXPECT_EQ(e.field, "/free_thresh");
    EXPECT_NE(e.message.find("has to be below occupied_thresh"), std::string::npos) << e.message;
  }
}

TEST(SiteMapErrors, ValidEdgeValuesAreAccepted) {
  EXPECT_TRUE(parse(map_yaml({{"free_thresh", "0"}, {"occupied_thresh", "1"}}), one_pixel()).ok());
  EXPECT_TRUE(parse(map_yaml({{"negate", "true"}}), one_pixel()).ok());
  EXPECT_TRUE(parse(map_yaml({{"origin", "[-1e3, 1e3, -3.1]"}}), one_pixel()).ok());
}

}  // namespace
}  // namespace agv
