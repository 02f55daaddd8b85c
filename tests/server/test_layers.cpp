// The build-time include check of server/check_layers.cmake: an include against the direction of
// dependencies must fail, an allowed one must pass.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;

int check(const fs::path& dir, const std::string& part, const std::string& allowed) {
  const std::string cmd = std::string("\"") + AGV_CMAKE + "\" -DPART=" + part +
                          " \"-DALLOWED=" + allowed + "\" -DDIR=" + dir.string() +
                          " -DSTAMP=" + (dir / "stamp").string() + " -P \"" + AGV_SOURCE_DIR +
                          "/server/check_layers.cmake\" >" + (dir / "log").string() + " 2>&1";
  return std::system(cmd.c_str());
}

fs::path part_with(const std::string& include_line) {
  const fs::path dir =
      fs::temp_directory_path() / ("agv_layers_" + std::to_string(::getpid()) + "_" +
                                   std::to_string(std::hash<std::string>{}(include_line)));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "x.cpp") << "// a source\n" << include_line << "\nint x = 0;\n";
  return dir;
}

TEST(Layers, AnIncludeAgainstTheDirectionFails) {
  const fs::path dir = part_with("#include \"server/runs/run_manager.hpp\"");
  EXPECT_NE(check(dir, "store", "core"), 0);
  std::ifstream log(dir / "log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("server/runs/run_manager.hpp"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir / "stamp"));
  fs::remove_all(dir);
}

TEST(Layers, AHeaderOutsideAnyPartFails) {
  const fs::path dir = part_with("#include \"server/api.hpp\"");
  EXPECT_NE(check(dir, "cli", "core;api"), 0);
  fs::remove_all(dir);
}

TEST(Layers, AllowedAndOwnIncludesPass) {
  const fs::path dir =
      part_with("#include \"server/core/clock.hpp\"\n#include \"server/store/x.hpp\"");
  EXPECT_EQ(check(dir, "store", "core"), 0);
  EXPECT_TRUE(fs::exists(dir / "stamp"));
  fs::remove_all(dir);
}

}  // namespace
