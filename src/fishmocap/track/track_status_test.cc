#include "fishmocap/track/track_status.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace fishmocap {
namespace {

// The words are those of docs/file-formats.md, each read back as itself.
TEST(TrackStatus, NamesAreTheDocumentedWordsAndReadBack) {
  const std::set<std::string> documented = {"ok",   "reinitialised", "depth_uncertain", "uncertain", "ambiguous",
                                            "lost", "no_silhouette", "no_input",        "gt"};
  std::set<std::string> names;
  for (TrackStatus status : kTrackStatuses) {
    names.insert(std::string(TrackStatusName(status)));
    EXPECT_EQ(TrackStatusFromName(TrackStatusName(status)), status);
  }
  EXPECT_EQ(names, documented);
  EXPECT_FALSE(TrackStatusFromName("OK"));
  EXPECT_FALSE(TrackStatusFromName("converged"));
  EXPECT_FALSE(TrackStatusFromName(""));
}

TEST(TrackStatus, TrustedDeterminedAndFittedPoses) {
  const std::set<TrackStatus> trusted = {TrackStatus::kOk, TrackStatus::kReinitialised, TrackStatus::kDepthUncertain,
                                         TrackStatus::kGroundTruth};
  const std::set<TrackStatus> fitted = {TrackStatus::kOk, TrackStatus::kReinitialised, TrackStatus::kDepthUncertain,
                                        TrackStatus::kUncertain, TrackStatus::kAmbiguous};
  for (TrackStatus status : kTrackStatuses) {
    const std::string name(TrackStatusName(status));
    EXPECT_EQ(HasTrustedPose(status), trusted.count(status) == 1) << name;
    EXPECT_EQ(HasDeterminedPose(status), trusted.count(status) == 1 && status != TrackStatus::kDepthUncertain) << name;
    EXPECT_EQ(IsFittedPose(status), fitted.count(status) == 1) << name;
  }
}

}  // namespace
}  // namespace fishmocap
