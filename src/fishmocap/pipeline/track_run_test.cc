#include "fishmocap/pipeline/track_run.h"

#include <gtest/gtest.h>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The filter's time step: --fps first, then the videos' own rate, then 57.
TEST(ResolveFrameRate, FpsThenTheVideosThenTheDefault) {
  TrackOptions options;
  EXPECT_EQ(ResolveFrameRate(options, {}), kDefaultFrameRate);
  EXPECT_EQ(ResolveFrameRate(options, {{"top", 30.0}, {"front", 29.97}}), 30.0);
  options.frame_rate = 120.0;
  EXPECT_EQ(ResolveFrameRate(options, {{"top", 30.0}}), 120.0);
  EXPECT_EQ(ResolveFrameRate(options, {}), 120.0);
}

TEST(ResolveFrameRate, ANegativeOrNonFiniteRateIsRejected) {
  TrackOptions options;
  options.masks = {{"top", "masks"}};
  options.frame_rate = -1.0;
  EXPECT_THROW(options.Check(), Error);
  options.frame_rate = std::numeric_limits<double>::infinity();
  EXPECT_THROW(options.Check(), Error);
  options.frame_rate = 0.0;
  EXPECT_NO_THROW(options.Check());
}

}  // namespace
}  // namespace fishmocap
