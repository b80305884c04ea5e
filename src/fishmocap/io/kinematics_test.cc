#include "fishmocap/io/kinematics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Joint tracks of a generated swimming motion, and the generator's motion.
struct SwimCase {
  JointTrack joints;
  FishMotion motion;
};

SwimCase MakeSwimCase(const SwimOptions& options, int num_frames) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  RigOptions rig_options;
  rig_options.num_bend = int(FishRig(model).chain().size()) - 1;
  const FishRig rig(model, rig_options);
  SwimCase result;
  result.motion = GenerateSwimming(rig, Eigen::Vector3d::Ones(), Tank(), 1, num_frames, options)[0];
  for (const Joint& joint : model.joints) result.joints.joint_names.push_back(joint.name);
  for (int f = 0; f < num_frames; ++f) {
    result.joints.frames.push_back(f);
    result.joints.positions.push_back(rig.JointPositions(result.motion.poses[f]));
  }
  return result;
}

// A straight, unbent fish gliding along +y at 0.05 m/s, nose 10° up.
TEST(ComputeKinematics, Nominal) {
  JointTrack track;
  track.fish = 3;
  track.joint_names = {"head", "mid", "tail"};
  const Eigen::Vector3d forward(0.0, std::cos(Radians(10.0)), std::sin(Radians(10.0)));
  for (int f = 0; f < 20; ++f) {
    const Eigen::Vector3d head = Eigen::Vector3d(0.1, 0.02, 0.05) + forward * 0.05 * f / 57.0;
    track.frames.push_back(100 + f);
    track.positions.push_back({head, head - 0.01 * forward, head - 0.03 * forward});
  }
  const std::vector<KinematicsRow> rows = ComputeKinematics(track, {}, {});
  ASSERT_EQ(rows.size(), 20u);
  for (const KinematicsRow& row : rows) {
    EXPECT_EQ(row.fish, 3);
    EXPECT_NEAR(*row.speed, 0.05, 1e-9);
    EXPECT_NEAR(*row.heading, 90.0, 1e-9);
    EXPECT_NEAR(*row.pitch, 10.0, 1e-9);
    EXPECT_NEAR(*row.turning_rate, 0.0, 1e-9);
    EXPECT_NEAR(*row.curvature, 0.0, 1e-6);
    EXPECT_FALSE(row.tail_beat_frequency);
  }
  EXPECT_FALSE(rows.front().acceleration);
  EXPECT_NEAR(*rows[5].acceleration, 0.0, 1e-9);
  EXPECT_NEAR(rows[0].time, 100.0 / 57.0, 1e-12);
  EXPECT_THROW(ComputeKinematics(track, {"head", "fin", "tail"}, {}), Error);
  EXPECT_THROW(ComputeKinematics(track, {}, KinematicsOptions{57.0, -1}), Error);
}

// A fish on a circle of radius r at speed v: turning rate v / r, body
// curvature of a chord polygon on the circle.
TEST(ComputeKinematics, CircleTurningRateAndCurvature) {
  const double radius = 0.05, speed = 0.04, fps = 57.0;
  JointTrack track;
  track.joint_names = {"a", "b", "c", "d"};
  for (int f = 0; f < 30; ++f) {
    std::vector<Eigen::Vector3d> joints;
    for (int j = 0; j < 4; ++j) {
      const double angle = (speed * f / fps - 0.01 * j) / radius;  // joints 1 cm of arc apart, behind the head
      joints.emplace_back(radius * std::cos(angle), radius * std::sin(angle), 0.05);
    }
    track.frames.push_back(f);
    track.positions.push_back(joints);
  }
  const std::vector<KinematicsRow> rows = ComputeKinematics(track, {}, {});
  const double chord = 2 * radius * std::sin(0.005 / radius);
  for (const KinematicsRow& row : rows) {
    EXPECT_NEAR(*row.turning_rate, Degrees(speed / radius), 1e-3);
    EXPECT_NEAR(*row.curvature, 2 * (0.01 / radius) / (3 * chord), 1e-6);
    // Along the spine: at each of the two interior joints, the turn 0.01 / r over one chord.
    ASSERT_EQ(row.spine_curvature.size(), 2u);
    for (double local : row.spine_curvature) EXPECT_NEAR(local, (0.01 / radius) / chord, 1e-6);
  }
  // The path: the head's 29 chords between consecutive frames. The mean
  // speed: central differences (chords over two frames) at 28 frames,
  // one-sided ones (chords over one frame) at the two ends.
  const KinematicsSummary summary = SummariseKinematics(rows);
  const double step = speed / fps / radius;  // radians per frame
  EXPECT_EQ(summary.frames, 30);
  EXPECT_NEAR(summary.path_length_m, 29 * 2 * radius * std::sin(0.5 * step), 1e-12);
  EXPECT_NEAR(*summary.mean_speed, (28 * radius * std::sin(step) + 2 * 2 * radius * std::sin(0.5 * step)) * fps / 30,
              1e-12);
  EXPECT_FALSE(summary.mean_tail_beat_frequency);
}

// A gap in the frames breaks the path: no length is counted across it.
TEST(SummariseKinematics, PathStopsAtGaps) {
  std::vector<KinematicsRow> rows(3);
  rows[0].frame = 0;
  rows[1].frame = 1;
  rows[1].position.x() = 0.01;
  rows[2].frame = 5;
  rows[2].position.x() = 0.5;
  rows[2].tail_beat_frequency = 4.0;
  const KinematicsSummary summary = SummariseKinematics(rows);
  EXPECT_NEAR(summary.path_length_m, 0.01, 1e-15);
  EXPECT_FALSE(summary.mean_speed);
  EXPECT_DOUBLE_EQ(*summary.mean_tail_beat_frequency, 4.0);
}

TEST(KinematicsChain, ModelChainOrFileOrder) {
  EXPECT_TRUE(KinematicsChain(nullptr).empty());
  const FishModel model = MakeSpeciesModel("guppy");
  const std::vector<std::string> chain = KinematicsChain(&model);
  ASSERT_GE(chain.size(), 3u);
  EXPECT_EQ(chain.front(), model.joints[FishRig(model).chain().front()].name);
}

// Speed against finite differences of the generator's root positions
// (forward differences, averaged over the two sides): raw, every frame
// within 5 %; smoothed over ±2 frames, which rounds off the burst onsets,
// within 5 % on average.
TEST(ComputeKinematics, SpeedMatchesGroundTruthFiniteDifferences) {
  const SwimCase swim = MakeSwimCase(SwimOptions{}, 400);
  for (int smooth : {0, 2}) {
    KinematicsOptions options;
    options.smooth_frames = smooth;
    const std::vector<KinematicsRow> rows = ComputeKinematics(swim.joints, {}, options);
    double worst = 0.0, sum = 0.0;
    for (size_t f = 1; f + 1 < rows.size(); ++f) {
      const std::vector<FishPose>& poses = swim.motion.poses;
      const double before = (poses[f].root_position - poses[f - 1].root_position).norm() * 57.0;
      const double after = (poses[f + 1].root_position - poses[f].root_position).norm() * 57.0;
      const double expected = 0.5 * (before + after);
      const double error = std::abs(*rows[f].speed - expected) / expected;
      worst = std::max(worst, error);
      sum += error;
    }
    const double mean = sum / double(rows.size() - 2);
    std::cout << "smoothing ±" << smooth << " frames: relative speed error mean " << mean << ", worst " << worst
              << "\n";
    EXPECT_LT(mean, 0.05);
    if (smooth == 0) {
      EXPECT_LT(worst, 0.05);
    }
  }
}

// Tail-beat frequency against the generator's (averaged over ±6 frames,
// about one beat, since a beat's frequency is a per-beat quantity). At a
// constant 4.5 Hz the mean and the median error are within 0.2 Hz; with the
// default 3–6 Hz bursts, whose onsets change the frequency within one beat,
// the median is within 0.2 Hz and the mean within 0.3 Hz.
TEST(ComputeKinematics, TailBeatFrequencyMatchesGenerator) {
  struct Case {
    double min_hz, max_hz;
  };
  for (const Case& c : {Case{4.5, 4.5}, Case{3.0, 6.0}}) {
    SwimOptions options;
    options.tail_beat_min_hz = c.min_hz;
    options.tail_beat_max_hz = c.max_hz;
    const SwimCase swim = MakeSwimCase(options, 600);
    const std::vector<KinematicsRow> rows = ComputeKinematics(swim.joints, {}, {});
    double worst = 0.0, sum = 0.0, amplitude = 0.0;
    std::vector<double> errors;
    int defined = 0;
    for (size_t f = 0; f < rows.size(); ++f) {
      if (!rows[f].tail_beat_frequency) continue;
      // The generator's frequency, averaged over about one beat around f.
      double expected = 0.0;
      int count = 0;
      for (int k = std::max(0, int(f) - 6); k <= std::min(int(rows.size()) - 1, int(f) + 6); ++k, ++count) {
        expected += swim.motion.tail_beat_hz[k];
      }
      expected /= count;
      const double error = std::abs(*rows[f].tail_beat_frequency - expected);
      worst = std::max(worst, error);
      sum += error;
      errors.push_back(error);
      amplitude += *rows[f].tail_beat_amplitude;
      ++defined;
    }
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    std::cout << c.min_hz << "-" << c.max_hz << " Hz: " << defined << " of " << rows.size()
              << " frames with a tail beat, mean error " << sum / defined << " Hz, median " << errors[errors.size() / 2]
              << " Hz, worst " << worst << " Hz, mean amplitude " << amplitude / defined << " m\n";
    EXPECT_GT(defined, int(rows.size()) * 9 / 10);
    EXPECT_LT(errors[errors.size() / 2], 0.2);
    EXPECT_LT(sum / defined, c.min_hz == c.max_hz ? 0.2 : 0.3);
  }
}

// The start of a track: the first sample is no extreme of the tail's
// oscillation (the track begins there, the tail does not turn), so the first
// beat is not shortened: over the first 30 frames at a constant 4.5 Hz every
// frequency given is within 0.3 Hz, for tracks starting at several phases.
TEST(ComputeKinematics, TailBeatAtTheStartOfATrack) {
  SwimOptions options;
  options.tail_beat_min_hz = options.tail_beat_max_hz = 4.5;
  const SwimCase swim = MakeSwimCase(options, 300);
  for (int start : {0, 3, 6, 9}) {
    JointTrack late = swim.joints;
    late.frames.erase(late.frames.begin(), late.frames.begin() + start);
    late.positions.erase(late.positions.begin(), late.positions.begin() + start);
    const std::vector<KinematicsRow> rows = ComputeKinematics(late, {}, {});
    double worst = 0.0;
    for (size_t f = 0; f < 30; ++f) {
      if (rows[f].tail_beat_frequency) worst = std::max(worst, std::abs(*rows[f].tail_beat_frequency - 4.5));
    }
    std::cout << "track from frame " << start << ": worst tail-beat error over its first 30 frames " << worst
              << " Hz\n";
    EXPECT_LT(worst, 0.3) << "start " << start;
  }
}

TEST(WriteKinematicsCsv, EmptyFieldsForMissingValues) {
  testing::TempDir dir;
  KinematicsRow row;
  row.frame = 4;
  row.fish = 1;
  row.speed = 0.25;
  WriteKinematicsCsv(dir / "k.csv", {row});
  std::ifstream stream(dir / "k.csv");
  std::string header, line;
  std::getline(stream, header);
  std::getline(stream, line);
  EXPECT_EQ(header.substr(0, 24), "frame,fish,time_s,x,y,z,");
  EXPECT_EQ(line, "4,1,0,0,0,0,0.25,,,,,,,,");
}

}  // namespace
}  // namespace fishmocap
