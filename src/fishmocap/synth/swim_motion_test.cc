#include "fishmocap/synth/swim_motion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fishmocap/model/species.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

struct Fixture {
  FishModel model = MakeSpeciesModel("sailfin_molly_female");
  FishRig rig = [this] {
    RigOptions options;
    options.num_bend = static_cast<int>(FishRig(model).chain().size()) - 1;
    return FishRig(model, options);
  }();
  Eigen::Vector3d scale = Eigen::Vector3d::Constant(0.05 / (model.Bounds()[1].x() - model.Bounds()[0].x()));
};

TEST(GenerateSwimming, Nominal) {
  const Fixture fixture;
  const Tank tank;
  SwimOptions options;
  const int frames = 570;  // 10 s
  const std::vector<FishMotion> motions = GenerateSwimming(fixture.rig, fixture.scale, tank, 1, frames, options);
  ASSERT_EQ(motions.size(), 1u);
  ASSERT_EQ(motions[0].poses.size(), static_cast<size_t>(frames));
  // Every vertex of every frame is in the water; the body comes within the
  // close-pass range of the front window at some frame.
  std::vector<Eigen::Vector3d> vertices;
  double closest_front = 1.0, min_margin = 1.0, max_step = 0.0;
  for (int frame = 0; frame < frames; ++frame) {
    const FishPose& pose = motions[0].poses[frame];
    fixture.rig.PoseVertices(pose, &vertices);
    double front = 1.0;
    for (const Eigen::Vector3d& v : vertices) {
      front = std::min(front, v.y());
      const double margin = std::min({v.x(), v.y(), v.z(), tank.inner_size.x() - v.x(), tank.inner_size.y() - v.y(),
                                      tank.water_level - v.z()});
      min_margin = std::min(min_margin, margin);
    }
    closest_front = std::min(closest_front, front);
    if (frame > 0) {
      max_step = std::max(max_step, (pose.root_position - motions[0].poses[frame - 1].root_position).norm());
    }
    EXPECT_GE(motions[0].tail_beat_hz[frame], options.tail_beat_min_hz);
    EXPECT_LE(motions[0].tail_beat_hz[frame], options.tail_beat_max_hz);
  }
  std::printf("[ figures  ] closest to the front window %.2f mm, smallest margin %.2f mm, largest step %.2f mm\n",
              1e3 * closest_front, 1e3 * min_margin, 1e3 * max_step);
  EXPECT_GT(min_margin, 0.0005) << "the body must stay in the water";
  EXPECT_LE(closest_front, options.close_pass_max + 0.0005);
  // A smooth path: no frame moves the root faster than 0.25 m/s.
  EXPECT_LT(max_step, 0.25 / options.frame_rate);
}

TEST(GenerateSwimming, DeterministicForASeed) {
  const Fixture fixture;
  SwimOptions options;
  options.seed = 5;
  const auto a = GenerateSwimming(fixture.rig, fixture.scale, Tank{}, 2, 60, options);
  const auto b = GenerateSwimming(fixture.rig, fixture.scale, Tank{}, 2, 60, options);
  for (int fish = 0; fish < 2; ++fish) {
    for (int frame = 0; frame < 60; ++frame) {
      EXPECT_EQ(a[fish].poses[frame].root_position, b[fish].poses[frame].root_position);
      EXPECT_EQ(a[fish].poses[frame].bend, b[fish].poses[frame].bend);
    }
  }
}

// Meeting fish (MeetingAt): a second after the start the two fish meet
// head to head, their roots closer than a fish length, and a third of a
// second later each heads back where it came from, the two apart again.
TEST(GenerateSwimming, MeetingFishMeetHeadToHeadAndTurnBack) {
  const Fixture fixture;
  Tank tank;
  tank.inner_size = Eigen::Vector3d(0.60, 0.30, 0.30);
  tank.water_level = 0.27;
  SwimOptions options;
  options.interaction = Interaction::kMeeting;
  const int meeting = int(options.frame_rate), later = meeting + int(options.frame_rate / 3);
  const std::vector<FishMotion> motions = GenerateSwimming(fixture.rig, fixture.scale, tank, 2, later + 1, options);
  ASSERT_EQ(motions.size(), 2u);
  const auto heading = [](const FishPose& pose) { return Eigen::Vector2d(std::cos(pose.yaw), std::sin(pose.yaw)); };
  const auto root = [&](int fish, int frame) { return motions[size_t(fish)].poses[size_t(frame)].root_position; };
  const Eigen::Vector2d towards_1 = (root(1, meeting) - root(0, meeting)).head<2>().normalized();
  EXPECT_LT((root(1, meeting) - root(0, meeting)).norm(), 0.05);
  EXPECT_GT((root(1, 0) - root(0, 0)).norm(), 0.08);
  EXPECT_GT(heading(motions[0].poses[size_t(meeting)]).dot(towards_1), 0.9);  // head to head
  EXPECT_LT(heading(motions[1].poses[size_t(meeting)]).dot(towards_1), -0.9);
  EXPECT_LT(heading(motions[0].poses[size_t(later)]).dot(towards_1), -0.9);  // turned back
  EXPECT_GT(heading(motions[1].poses[size_t(later)]).dot(towards_1), 0.9);
  EXPECT_GT((root(1, later) - root(0, later)).norm(), (root(1, meeting) - root(0, meeting)).norm() + 0.01);
}

TEST(GenerateSwimming, RejectsAFishTooLargeForTheTank) {
  const Fixture fixture;
  Tank tiny;
  tiny.inner_size = Eigen::Vector3d(0.05, 0.05, 0.05);
  tiny.water_level = 0.04;
  EXPECT_THROW(GenerateSwimming(fixture.rig, fixture.scale, tiny, 1, 10, SwimOptions{}), Error);
}

}  // namespace
}  // namespace fishmocap
