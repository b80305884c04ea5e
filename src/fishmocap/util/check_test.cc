#include "fishmocap/util/check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace fishmocap {
namespace {

using ::testing::HasSubstr;

TEST(Check, Nominal) { EXPECT_NO_THROW(FISHMOCAP_CHECK(1 + 1 == 2) << "never built"); }

TEST(Check, ThrowsWithLocationConditionAndContext) {
  try {
    const int value = 3;
    FISHMOCAP_CHECK_GT(value, 4) << "value must exceed 4";
    FAIL() << "no throw";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), HasSubstr("check_test.cc:"));
    EXPECT_THAT(error.what(), HasSubstr("(value) > (4)"));
    EXPECT_THAT(error.what(), HasSubstr("3 vs 4"));
    EXPECT_THAT(error.what(), HasSubstr("value must exceed 4"));
  }
}

TEST(Check, ThrowMacroKeepsTheUserMessageOnly) {
  try {
    FISHMOCAP_THROW("scene.json: tank.water_level: must be > 0 metres");
    FAIL() << "no throw";
  } catch (const Error& error) {
    EXPECT_STREQ(error.what(), "scene.json: tank.water_level: must be > 0 metres");
  }
}

}  // namespace
}  // namespace fishmocap
