#include "fishmocap/track/track_lifecycle.h"

#include <gtest/gtest.h>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

TrackLifecycle Lifecycle(int confirm_frames, int max_coast_frames) {
  TrackLifecycleOptions options;
  options.confirm_frames = confirm_frames;
  options.max_coast_frames = max_coast_frames;
  return TrackLifecycle(options);
}

TEST(TrackLifecycle, AnIdWithoutATrackHasEnded) {
  const TrackLifecycle lifecycle = Lifecycle(3, 5);
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kEnded);
  EXPECT_FALSE(lifecycle.has_track());
}

TEST(TrackLifecycle, ConfirmedAfterItsFramesInARowTheStartIncluded) {
  TrackLifecycle lifecycle = Lifecycle(3, 5);
  lifecycle.Start();
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kTentative);
  lifecycle.Step(TrackStatus::kOk);
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kTentative);
  EXPECT_EQ(lifecycle.frames_in_phase(), 2);
  lifecycle.Step(TrackStatus::kDepthUncertain);  // a fit that matches holds it
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kConfirmed);
  EXPECT_EQ(lifecycle.frames_in_phase(), 1);
}

TEST(TrackLifecycle, OneConfirmFrameConfirmsAtTheStart) {
  TrackLifecycle lifecycle = Lifecycle(1, 5);
  lifecycle.Start();
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kConfirmed);
}

TEST(TrackLifecycle, ATentativeTrackThatIsNotHeldEnds) {
  for (TrackStatus miss : {TrackStatus::kLost, TrackStatus::kNoSilhouette, TrackStatus::kNoInput}) {
    TrackLifecycle lifecycle = Lifecycle(3, 5);
    lifecycle.Start();
    lifecycle.Step(TrackStatus::kOk);
    lifecycle.Step(miss);
    EXPECT_EQ(lifecycle.phase(), TrackPhase::kEnded) << TrackStatusName(miss);
  }
}

TEST(TrackLifecycle, AConfirmedTrackCoastsAndComesBack) {
  TrackLifecycle lifecycle = Lifecycle(1, 5);
  lifecycle.Start();
  lifecycle.Step(TrackStatus::kLost);
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kCoasting);
  lifecycle.Step(TrackStatus::kNoSilhouette);
  EXPECT_EQ(lifecycle.frames_in_phase(), 2);
  lifecycle.Step(TrackStatus::kUncertain);  // fitted, though not trusted: held
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kConfirmed);
  EXPECT_EQ(lifecycle.frames_in_phase(), 1);
}

// It coasts max_coast_frames frames, and ends at the next that misses.
TEST(TrackLifecycle, ACoastingTrackEndsAfterItsLongestCoast) {
  TrackLifecycle lifecycle = Lifecycle(1, 4);
  lifecycle.Start();
  for (int frame = 1; frame <= 4; ++frame) {
    lifecycle.Step(TrackStatus::kNoSilhouette);
    EXPECT_EQ(lifecycle.phase(), TrackPhase::kCoasting) << frame;
  }
  lifecycle.Step(TrackStatus::kNoSilhouette);
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kEnded);
  lifecycle.Start();  // the id starts again
  EXPECT_EQ(lifecycle.phase(), TrackPhase::kConfirmed);
}

TEST(TrackLifecycle, EndAndMisuse) {
  TrackLifecycle lifecycle = Lifecycle(3, 4);
  EXPECT_THROW(lifecycle.Step(TrackStatus::kOk), Error);
  lifecycle.Start();
  EXPECT_THROW(lifecycle.Start(), Error);
  lifecycle.End();
  EXPECT_FALSE(lifecycle.has_track());
  EXPECT_THROW(Lifecycle(0, 4), Error);
  EXPECT_THROW(Lifecycle(3, 0), Error);
}

}  // namespace
}  // namespace fishmocap
