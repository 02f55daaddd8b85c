// Parameter ranges declared once per struct: the words they are described with, and that the
// struct tables cover every numeric field validate() used to check.
#include "control/param_range.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "control/guidance.hpp"
#include "control/kinematics.hpp"
#include "control/smc.hpp"

namespace agv {
namespace {

TEST(ParamRange, DescribesEachKindOfInterval) {
  EXPECT_EQ(kPositiveRange.text(), "> 0");
  EXPECT_EQ(kNonNegativeRange.text(), ">= 0");
  EXPECT_EQ((ParamRange{-kUnbounded, false, 0.0, true}).text(), "< 0");
  EXPECT_EQ((ParamRange{0.0, true, 1.0, false}).text(), "in (0, 1]");
  EXPECT_EQ((ParamRange{2.0, false, 7200.0, false}).text(), "in [2, 7200]");
  EXPECT_EQ(ParamRange{}.text(), "");
}

TEST(ParamRange, AdmitsOnlyFiniteValuesInside) {
  const ParamRange unit{0.0, true, 1.0, false};
  EXPECT_FALSE(unit.admits(0.0));
  EXPECT_TRUE(unit.admits(1.0));
  EXPECT_FALSE(unit.admits(1.0000001));
  EXPECT_FALSE(ParamRange{}.admits(std::numeric_limits<double>::infinity()));
  EXPECT_FALSE(ParamRange{}.admits(std::nan("")));
}

TEST(ParamRange, ValidateNamesFieldRangeAndNote) {
  DriveParams d;
  d.max_wheel_speed_radps = -1.0;
  EXPECT_EQ(d.validate(),
            (std::vector<std::string>{"max_wheel_speed_radps must be >= 0 (0 = derived)"}));
  GuidanceParams g;
  g.capture_leave_m = 0.1;
  EXPECT_EQ(
      g.validate(),
      (std::vector<std::string>{"capture_leave_m must be >= capture_enter_m for the hysteresis"}));
  // An ordering is not judged while one of its fields is out of range.
  g.capture_enter_m = -1.0;
  EXPECT_EQ(g.validate(), (std::vector<std::string>{"capture_enter_m must be > 0"}));
}

}  // namespace
}  // namespace agv
