#include "fishmocap/track/fish_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <tuple>

#include "fishmocap/fit/ray_traced_contours.h"
#include "fishmocap/model/species.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {
namespace {

// A 40 × 30 cm tank with 5 cm of water, seen by a camera 1 m above its
// centre (through the surface) and one in front of its front wall.
class FishTrackerTest : public ::testing::Test {
 protected:
  FishTrackerTest()
      : tank_(MakeTank()),
        top_(MakeTop(tank_)),
        front_(MakeFront(tank_)),
        model_(MakeSpeciesModel("guppy")),
        rig_(model_),
        extractor_(model_) {}

  static Tank MakeTank() {
    Tank tank;
    tank.inner_size = Eigen::Vector3d(0.4, 0.3, 0.1);
    tank.water_level = 0.05;
    return tank;
  }
  static RefractiveCamera MakeTop(const Tank& tank) {
    const Eigen::Matrix3d down = (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
    const Eigen::Vector3d center(0.2, 0.15, 1.0);
    return RefractiveCamera(PinholeCamera(640, 480, 500, 500, 319.5, 239.5),
                            Rigid3d(Eigen::Quaterniond(down), -(down * center)),
                            MakeInterface(tank, ViewThrough::kWaterSurface));
  }
  // Looking along +y through the wall y = 0, image x along world x, image y
  // along world −z.
  static RefractiveCamera MakeFront(const Tank& tank) {
    const Eigen::Matrix3d rotation = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished();
    const Eigen::Vector3d center(0.2, -0.6, 0.025);
    return RefractiveCamera(PinholeCamera(640, 480, 800, 800, 319.5, 239.5),
                            Rigid3d(Eigen::Quaterniond(rotation), -(rotation * center)),
                            MakeInterface(tank, ViewThrough::kFront));
  }

  // An observation of one pixel (its centroid is the pixel).
  static FishObservation At(const Eigen::Vector2d& pixel) {
    FishObservation observation;
    observation.points = {pixel + Eigen::Vector2d(-1, 0), pixel + Eigen::Vector2d(1, 0)};
    observation.centroid = pixel;
    return observation;
  }
  Eigen::Vector2d PixelOf(const RefractiveCamera& camera, const Eigen::Vector3d& point) const {
    Eigen::Vector2d pixel;
    EXPECT_EQ(camera.Project(point, RefractionMethod::kExact, &pixel), Visibility::kOk);
    return pixel;
  }

  // A fitted frame at `root` with the given position covariance (m²).
  FitResult FitAt(const Eigen::Vector3d& root, const Eigen::Matrix3d& position_covariance) const {
    FitResult fit;
    fit.params.assign(size_t(rig_.layout().Size()), 0.0);
    for (int k = 0; k < 3; ++k) fit.params[size_t(k)] = root(k);
    for (int k = 0; k < 3; ++k) fit.params[size_t(rig_.layout().ScaleIndex() + k)] = 1.0;
    const Eigen::Index n = rig_.layout().Size();
    fit.covariance = Eigen::MatrixXd::Identity(n, n) * 1e-8;
    fit.covariance.block<3, 3>(PoseLayout::kX, PoseLayout::kX) = position_covariance;
    fit.sigmas.clear();
    for (Eigen::Index i = 0; i < n; ++i) fit.sigmas.push_back(std::sqrt(fit.covariance(i, i)));
    fit.position_covariance = 1e6 * position_covariance;
    return fit;
  }
  // The tank and the two cameras as a scene (for RayTracedContours).
  Scene TwoViewScene() const {
    Scene scene;
    scene.tank = tank_;
    for (const auto& [name, camera, face] :
         {std::tuple{"top", &top_, ViewThrough::kWaterSurface}, std::tuple{"front", &front_, ViewThrough::kFront}}) {
      scene.cameras.push_back({name, camera->pinhole(), camera->cam_from_world(), face, true});
    }
    return scene;
  }
  // Both views' ray-traced contours of the fish at `pose`, as observations
  // (top, front).
  std::vector<FishObservation> ObservedAt(const FishPose& pose) const {
    const std::vector<std::vector<Eigen::Vector2d>> contours = RayTracedContours(TwoViewScene(), model_, rig_, pose);
    std::vector<FishObservation> observed(2);
    for (size_t v = 0; v < 2; ++v) {
      observed[v].points = contours[v];
      for (const Eigen::Vector2d& p : contours[v]) observed[v].centroid += p / double(contours[v].size());
    }
    return observed;
  }
  FishTracker MakeTracker() const {
    return FishTracker(options_, 57.0, rig_, extractor_, FitOptions(), tank_, &database_);
  }
  std::vector<ViewObservation> Seen(const RefractiveCamera& camera) const {
    return {{&camera, {Eigen::Vector2d(1, 1)}, true}};
  }

  Tank tank_;
  RefractiveCamera top_, front_;
  FishModel model_;
  FishRig rig_;
  ContourExtractor extractor_;
  FishTrackerOptions options_;
  mutable SharedInitialisationDatabase database_;
};

TEST_F(FishTrackerTest, ObservedBlobsKeepTheirOrderAndTheirCentroid) {
  std::vector<ObservedBlob> blobs(3);
  blobs[0].points = {{0, 0}, {2, 0}};
  blobs[1].points = {{10, 10}};
  blobs[2].points = {{4, 6}, {6, 6}};
  const FishObservation observation = ObserveBlobs(blobs, {2, 0});
  ASSERT_EQ(observation.points.size(), 4u);
  EXPECT_EQ(observation.points[0], Eigen::Vector2d(4, 6));
  EXPECT_EQ(observation.points[3], Eigen::Vector2d(2, 0));
  EXPECT_TRUE(observation.centroid.isApprox(Eigen::Vector2d(3, 3)));
  EXPECT_TRUE(ObserveBlobs(blobs, {}).points.empty());
}

// Two views: where the refracted rays through the pixels that see a point
// meet, which is that point.
TEST_F(FishTrackerTest, InitialPositionOfTwoViewsIsWhereTheirRaysMeet) {
  const Eigen::Vector3d point(0.13, 0.11, 0.021);
  const std::optional<Eigen::Vector3d> found =
      InitialPosition({&top_, &front_}, {At(PixelOf(top_, point)), At(PixelOf(front_, point))}, tank_);
  ASSERT_TRUE(found);
  EXPECT_LT((*found - point).norm(), 1e-6);
}

// One view: on the ray through the pixel, at the point nearest the middle
// of the water, inside it; no view: nothing.
TEST_F(FishTrackerTest, InitialPositionOfOneViewLiesOnItsRay) {
  const Eigen::Vector3d point(0.13, 0.11, 0.021);
  const std::optional<Eigen::Vector3d> found = InitialPosition({&top_, &front_}, {At(PixelOf(top_, point)), {}}, tank_);
  ASSERT_TRUE(found);
  EXPECT_LT((PixelOf(top_, *found) - PixelOf(top_, point)).norm(), 1e-3);
  EXPECT_TRUE(tank_.WaterVolume().contains(*found));
  EXPECT_FALSE(InitialPosition({&top_, &front_}, {{}, {}}, tank_));
}

TEST_F(FishTrackerTest, InsideWaterKeepsTwoMillimetresFromTheFaces) {
  EXPECT_TRUE(InsideWater(Eigen::Vector3d(0.2, 0.1, 0.03), tank_).isApprox(Eigen::Vector3d(0.2, 0.1, 0.03)));
  EXPECT_TRUE(InsideWater(Eigen::Vector3d(-1, 0.1, 0.5), tank_).isApprox(Eigen::Vector3d(0.002, 0.1, 0.048)));
}

TEST_F(FishTrackerTest, AFitIsTrustedUpToTheLostDistance) {
  const FishTracker tracker = MakeTracker();
  FitResult fit;
  fit.status = FitStatus::kConverged;
  fit.model_median_px = options_.lost_distance_px;
  EXPECT_TRUE(tracker.Trusted(fit));
  fit.model_median_px = 1.01 * options_.lost_distance_px;
  EXPECT_FALSE(tracker.Trusted(fit));
  fit.model_median_px = 0.0;
  fit.status = FitStatus::kNoSilhouette;
  EXPECT_FALSE(tracker.Trusted(fit));
}

// The status by the position's σ against a tenth of the fish's length.
TEST_F(FishTrackerTest, PlacedPosesByTheirPositionUncertainty) {
  const FishTracker tracker = MakeTracker();
  double low = 0, high = 0;
  for (const Eigen::Vector3d& p : rig_.rest_positions()) {
    low = std::min(low, p.x());
    high = std::max(high, p.x());
  }
  const double limit = FishTracker::kUncertainLengths * (high - low);  // metres
  const Eigen::Vector3d root(0.2, 0.15, 0.025);
  const Eigen::Vector3d small(0.5 * limit, 0.5 * limit, 0.5 * limit), large(0.5 * limit, 0.5 * limit, 3 * limit);
  FitResult fit = FitAt(root, small.cwiseAbs2().asDiagonal());
  EXPECT_EQ(tracker.PlacePose(Seen(top_), &fit), TrackStatus::kOk);
  // Open along z only: the top camera's line of sight there.
  fit = FitAt(root, large.cwiseAbs2().asDiagonal());
  EXPECT_EQ(tracker.PlacePose(Seen(top_), &fit), TrackStatus::kDepthUncertain);
  // …but across the front camera's (along y).
  fit = FitAt(root, large.cwiseAbs2().asDiagonal());
  EXPECT_EQ(tracker.PlacePose(Seen(front_), &fit), TrackStatus::kUncertain);
  // Open on two axes.
  fit = FitAt(root, Eigen::Vector3d(3 * limit, 0.5 * limit, 3 * limit).cwiseAbs2().asDiagonal());
  EXPECT_EQ(tracker.PlacePose(Seen(top_), &fit), TrackStatus::kUncertain);
  // Without a covariance.
  fit.sigmas.clear();
  EXPECT_EQ(tracker.PlacePose(Seen(top_), &fit), TrackStatus::kUncertain);
}

// A depth_uncertain pose's variance along the line of sight is that of a
// uniform position on the water's depth below the root (the top camera
// looks straight down at the tank's centre: the chord is the water column,
// 5 cm), and the axes across it keep theirs.
TEST_F(FishTrackerTest, DepthUncertainPosesSpreadOverTheWaterAlongTheRay) {
  const FishTracker tracker = MakeTracker();
  const Eigen::Vector3d root(0.2, 0.15, 0.025);
  FitResult fit = FitAt(root, Eigen::Vector3d(1e-4, 1e-4, 8e-3).cwiseAbs2().asDiagonal());
  ASSERT_EQ(tracker.PlacePose(Seen(top_), &fit), TrackStatus::kDepthUncertain);
  const double depth = tank_.water_level;
  EXPECT_NEAR(fit.sigmas[PoseLayout::kZ], depth / std::sqrt(12.0), 1e-3 * depth);
  EXPECT_NEAR(fit.sigmas[PoseLayout::kX], 1e-4, 1e-9);
  EXPECT_NEAR(fit.position_covariance(2, 2), 1e6 * depth * depth / 12.0, 1e-3 * 1e6 * depth * depth / 12.0);
  // The σ written, about the fit's position: off the middle of the water
  // column, the mean square distance to a uniform position on it, averaged.
  fit = FitAt(Eigen::Vector3d(0.2, 0.15, 0.01), Eigen::Vector3d(1e-4, 1e-4, 8e-3).cwiseAbs2().asDiagonal());
  ASSERT_EQ(tracker.PlacePose(Seen(top_), &fit), TrackStatus::kDepthUncertain);
  double mean_square = 0.0;
  constexpr int kSteps = 100000;
  for (int i = 0; i < kSteps; ++i) mean_square += std::pow(depth * (i + 0.5) / kSteps - 0.01, 2) / kSteps;
  EXPECT_NEAR(fit.error_sigmas[PoseLayout::kZ], std::sqrt(mean_square), 1e-3 * depth);
  EXPECT_NEAR(fit.sigmas[PoseLayout::kZ], depth / std::sqrt(12.0), 1e-3 * depth);
  // Wider than the water: narrowed to it.
  fit = FitAt(root, Eigen::Vector3d(1e-4, 1e-4, 0.5).cwiseAbs2().asDiagonal());
  ASSERT_EQ(tracker.PlacePose(Seen(top_), &fit), TrackStatus::kDepthUncertain);
  EXPECT_NEAR(fit.sigmas[PoseLayout::kZ], depth / std::sqrt(12.0), 1e-3 * depth);
  EXPECT_NEAR(fit.sigmas[PoseLayout::kX], 1e-4, 1e-9);
}

// The mirror across a line of sight puts every joint (they lie on the fish's
// median plane) where the reflection of the original's in the plane across
// that line through the root is.
TEST_F(FishTrackerTest, TheMirrorAcrossALineOfSightReflectsTheJoints) {
  FishPose pose;
  pose.root_position = Eigen::Vector3d(0.2, 0.15, 0.025);
  pose.yaw = 0.7;
  pose.pitch = 0.3;
  pose.roll = 0.2;
  pose.bend.assign(size_t(rig_.layout().num_bend), 0.25);
  const std::vector<double> params = rig_.layout().Pack(pose);
  const Eigen::Vector3d line_of_sight = Eigen::Vector3d(0.3, -0.9, 0.4).normalized();
  const std::vector<double> mirrored = MirrorAcrossLineOfSight(params, rig_.layout(), line_of_sight);
  const Eigen::Matrix3d reflection = Eigen::Matrix3d::Identity() - 2.0 * line_of_sight * line_of_sight.transpose();
  const std::vector<Eigen::Vector3d> joints = rig_.JointPositions(pose);
  const std::vector<Eigen::Vector3d> mirrored_joints = rig_.JointPositions(rig_.layout().Unpack(mirrored));
  ASSERT_EQ(joints.size(), mirrored_joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    const Eigen::Vector3d expected = pose.root_position + reflection * (joints[j] - pose.root_position);
    EXPECT_LT((mirrored_joints[j] - expected).norm(), 1e-9) << "joint " << j;
  }
}

// A straight fish turned end for end lies along the same line with its
// joints' mean where it was, its snout where its tail pointed.
TEST_F(FishTrackerTest, AFishTurnedEndForEndCoversTheSameLine) {
  FishPose pose;
  pose.root_position = Eigen::Vector3d(0.2, 0.15, 0.025);
  pose.yaw = 0.7;
  pose.pitch = 0.3;
  pose.bend.assign(size_t(rig_.layout().num_bend), 0.0);
  const std::vector<Eigen::Vector3d> joints = rig_.JointPositions(pose);
  const std::vector<Eigen::Vector3d> turned =
      rig_.JointPositions(rig_.layout().Unpack(TurnedEndForEnd(rig_.layout().Pack(pose), rig_)));
  ASSERT_EQ(joints.size(), turned.size());
  const auto mean = [](const std::vector<Eigen::Vector3d>& points) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : points) sum += p;
    return Eigen::Vector3d(sum / double(points.size()));
  };
  EXPECT_LT((mean(turned) - mean(joints)).norm(), 1e-9);
  const Eigen::Vector3d axis = (joints.front() - joints.back()).normalized();
  EXPECT_NEAR((turned.front() - turned.back()).normalized().dot(axis), -1.0, 1e-9);
  for (const Eigen::Vector3d& joint : turned) {
    const Eigen::Vector3d off_axis = (joint - joints.front()) - (joint - joints.front()).dot(axis) * axis;
    EXPECT_LT(off_axis.norm(), 1e-9);
  }
}

// A track that starts on a blob other fish share (merged into one
// silhouette) was fitted alone to all of it, so its start may lie on
// another fish's part: the row is uncertain. The same start on blobs of its
// own is ok.
TEST_F(FishTrackerTest, AStartOnAMergedBlobIsUncertain) {
  FishPose pose;
  pose.root_position = Eigen::Vector3d(0.2, 0.15, 0.025);
  pose.yaw = 0.4;
  pose.bend.assign(size_t(rig_.layout().num_bend), 0.0);
  options_.init_candidates = 0;  // the grid of short fits: no database to build
  std::vector<double> defaults(size_t(rig_.layout().Size()), 0.0);
  for (int k = 0; k < 3; ++k) defaults[size_t(rig_.layout().ScaleIndex() + k)] = 1.0;
  for (const bool shared : {false, true}) {
    std::vector<FishObservation> observed = ObservedAt(pose);
    observed[1].shared = shared;  // the front view's blob
    FishTracker tracker = MakeTracker();
    const std::optional<FishTracker::Frame> first = tracker.Step({&top_, &front_}, observed, defaults);
    ASSERT_TRUE(first);
    EXPECT_EQ(first->status, shared ? TrackStatus::kUncertain : TrackStatus::kOk);
    const Eigen::Vector3d root(first->params[0], first->params[1], first->params[2]);
    EXPECT_LT(1e3 * (root - pose.root_position).norm(), 0.5);  // the same fit either way
  }
}

// A track moves the fish tail first when its filter's velocity has a
// component against the heading (ForwardAxis) faster than
// tail_first_lengths_per_s body lengths per second by twice its σ: the
// filter is fed poses that move along a line at a speed, backwards, forwards
// or across: precise ones (σ 0.01 mm) for 20 frames or for just enough
// frames to count tail_first_frames steps, or one too few; or poses of σ
// 3 mm (the filter does not know the speed yet).
TEST_F(FishTrackerTest, ATrackThatMovesAgainstItsHeadingSwimsTailFirst) {
  double low = 0.0, high = 0.0;
  for (const Eigen::Vector3d& p : rig_.rest_positions()) {
    low = std::min(low, p.x());
    high = std::max(high, p.x());
  }
  const double length = high - low, yaw = 0.7, pitch = 0.2;
  options_.tail_first_lengths_per_s = 0.5;
  const Eigen::Vector3d heading(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch));
  const std::vector<double> unconstrained(size_t(rig_.layout().Size()), 1e3);
  // Moves at `lengths_per_s` body lengths per second, along `direction`.
  const auto swims_tail_first = [&](double lengths_per_s, const Eigen::Vector3d& direction, int frames = 20,
                                    double sigma = 1e-5) {
    FishTracker tracker = MakeTracker();
    EXPECT_FALSE(tracker.SwimsTailFirst());
    for (int frame = 0; frame < frames; ++frame) {
      const Eigen::Vector3d root =
          Eigen::Vector3d(0.2, 0.15, 0.025) + direction * (lengths_per_s * length * frame / 57.0);
      FitResult fit = FitAt(root, Eigen::Matrix3d::Identity() * sigma * sigma);
      fit.params[PoseLayout::kYaw] = yaw;
      fit.params[PoseLayout::kPitch] = pitch;
      if (frame == 0) {
        tracker.Restart(fit, {&top_}, {At(PixelOf(top_, root))});
      } else {
        tracker.Accept(fit, unconstrained, Seen(top_));
      }
    }
    return tracker.SwimsTailFirst();
  };
  const Eigen::Vector3d across = heading.cross(Eigen::Vector3d::UnitZ()).normalized();
  EXPECT_TRUE(swims_tail_first(3.0, -heading));
  EXPECT_TRUE(swims_tail_first(3.0, (across - heading).normalized()));  // 2.1 lengths/s against the heading
  EXPECT_TRUE(swims_tail_first(3.0, -heading, 1 + options_.tail_first_frames));
  EXPECT_FALSE(swims_tail_first(3.0, -heading, options_.tail_first_frames));  // not yet tail_first_frames in a row
  EXPECT_FALSE(swims_tail_first(3.0, -heading, 1 + options_.tail_first_frames, 3e-3));  // a speed not yet measured
  EXPECT_FALSE(swims_tail_first(0.4, -heading));
  EXPECT_FALSE(swims_tail_first(3.0, heading));
  EXPECT_FALSE(swims_tail_first(3.0, across));
}

// A track that follows a fish turned end for end (as a start in a merged
// silhouette can leave it) moves it tail first: once its filter says so, it
// is fitted turned, and from then on follows the fish head first. The fish
// swims along its heading at 3 lengths per second, ray-traced in both views;
// the track restarts at its first pose turned end for end.
TEST_F(FishTrackerTest, ATrackThatSwimsTailFirstIsTurnedEndForEnd) {
  options_.init_database.pitch_limit_deg = 30.0;  // a smaller database, rendered faster
  const double yaw = 0.4, speed = 0.09;           // m/s
  const Eigen::Vector3d heading(std::cos(yaw), std::sin(yaw), 0.0);
  const auto pose_at = [&](int frame) {
    FishPose pose;
    pose.bend.assign(size_t(rig_.layout().num_bend), 0.0);
    pose.yaw = yaw;
    pose.root_position = Eigen::Vector3d(0.15, 0.12, 0.025) + heading * (speed * frame / 57.0);
    return pose;
  };
  const auto observed_at = [&](int frame) { return ObservedAt(pose_at(frame)); };
  const auto yaw_error_deg = [&](const FishTracker::Frame& frame) {
    return std::abs(std::remainder(frame.params[PoseLayout::kYaw] - yaw, 2.0 * kPi)) * 180.0 / kPi;
  };
  const auto follow = [&](double tail_first_lengths_per_s, int* first_head_first) {
    options_.tail_first_lengths_per_s = tail_first_lengths_per_s;
    FishTracker tracker = MakeTracker();
    std::vector<double> defaults(size_t(rig_.layout().Size()), 0.0);
    for (int k = 0; k < 3; ++k) defaults[size_t(rig_.layout().ScaleIndex() + k)] = 1.0;
    FitResult turned = FitAt(pose_at(0).root_position, Eigen::Matrix3d::Identity() * 1e-8);
    turned.params = TurnedEndForEnd(rig_.layout().Pack(pose_at(0)), rig_);
    tracker.Restart(turned, {&top_, &front_}, observed_at(0));
    *first_head_first = -1;
    int trusted_turned = 0;
    for (int frame = 1; frame < 30; ++frame) {
      const std::optional<FishTracker::Frame> result = tracker.Step({&top_, &front_}, observed_at(frame), defaults);
      // Poses marked ok (as above, depth_uncertain ones are honest about a
      // depth these small views leave open).
      if (!result || (result->status != TrackStatus::kOk && result->status != TrackStatus::kReinitialised)) continue;
      if (yaw_error_deg(*result) > 90.0) {
        ++trusted_turned;
        EXPECT_LT(*first_head_first, 0) << "turned again at frame " << frame;
      } else if (*first_head_first < 0) {
        *first_head_first = frame;
      }
      if (*first_head_first >= 0) {
        const Eigen::Vector3d root(result->params[0], result->params[1], result->params[2]);
        EXPECT_LT(1e3 * (root - pose_at(frame).root_position).norm(), 0.5) << "frame " << frame;
      }
    }
    return trusted_turned;
  };
  int first_head_first = -1, without_test = -1;
  const int turned_frames = follow(0.5, &first_head_first);
  const int turned_frames_without = follow(0.0, &without_test);
  std::printf(
      "[ figures ] a track turned end for end: head first from frame %d (%d frames ok turned); without the "
      "tail-first test from frame %d (%d)\n",
      first_head_first, turned_frames, without_test, turned_frames_without);
  EXPECT_GE(first_head_first, 1);
  EXPECT_LE(first_head_first, 10);
  EXPECT_GT(turned_frames_without, 0);  // the views alone keep the turned track trusted
}

// A fit that moves the root or the yaw farther from the prediction than
// max_jump_sigmas times the prediction's and the fit's combined σ jumps: the
// track is started on a ray-traced fish seen by both cameras, and fits are
// put at the prediction and beyond it.
TEST_F(FishTrackerTest, AFitBeyondTheMotionModelJumps) {
  FishPose pose;
  pose.root_position = Eigen::Vector3d(0.2, 0.15, 0.025);
  pose.yaw = 0.4;
  pose.bend.assign(size_t(rig_.layout().num_bend), 0.0);
  const std::vector<FishObservation> observed = ObservedAt(pose);
  options_.init_candidates = 0;  // the grid of short fits: no database to build
  FishTracker tracker = MakeTracker();
  std::vector<double> defaults(size_t(rig_.layout().Size()), 0.0);
  for (int k = 0; k < 3; ++k) defaults[size_t(rig_.layout().ScaleIndex() + k)] = 1.0;
  const std::optional<FishTracker::Frame> first = tracker.Step({&top_, &front_}, observed, defaults);
  ASSERT_TRUE(first && HasTrustedPose(first->status));
  ASSERT_TRUE(tracker.filter().initialized());
  const std::vector<double> predicted = tracker.filter().PredictNext(), sigma = tracker.filter().PredictNextSigma();
  FitResult fit;
  fit.params = predicted;
  fit.sigmas.assign(predicted.size(), 1e-6);
  EXPECT_FALSE(tracker.Jumps(fit));
  for (int i : {int(PoseLayout::kX), int(PoseLayout::kZ), int(PoseLayout::kYaw)}) {
    const double allowed = options_.max_jump_sigmas * std::hypot(sigma[size_t(i)], 1e-6);
    fit.params = predicted;
    fit.params[size_t(i)] += 0.9 * allowed;
    EXPECT_FALSE(tracker.Jumps(fit)) << "parameter " << i;
    fit.params[size_t(i)] = predicted[size_t(i)] - 1.1 * allowed;
    EXPECT_TRUE(tracker.Jumps(fit)) << "parameter " << i;
  }
  // The re-initialisation's motion cost: 0 at the prediction, ½ k² for a
  // step of k combined σ on one of x, y, z, yaw (yaw wrapped).
  fit.params = predicted;
  EXPECT_NEAR(tracker.MotionCost(fit), 0.0, 1e-12);
  for (int i : {int(PoseLayout::kX), int(PoseLayout::kY), int(PoseLayout::kYaw)}) {
    fit.params = predicted;
    fit.params[size_t(i)] += 3.0 * std::hypot(sigma[size_t(i)], 1e-6) + (i == PoseLayout::kYaw ? 2.0 * kPi : 0.0);
    EXPECT_NEAR(tracker.MotionCost(fit), 4.5, 1e-6) << "parameter " << i;
  }
  fit.sigmas.clear();  // no covariance: no test
  EXPECT_FALSE(tracker.Jumps(fit));
}

// A fish that leaves every view and reappears elsewhere (as a recording
// cut or looped, or a fish hidden while it swam on): the track coasts, is
// re-initialised where the fish is, and from there follows it; no pose it
// trusts is far from the truth, and it is trusted again within a few frames.
TEST_F(FishTrackerTest, AFishThatReappearsElsewhereIsFollowedThere) {
  options_.init_database.pitch_limit_deg = 30.0;  // a smaller database, rendered faster
  FishTracker tracker = MakeTracker();
  std::vector<double> defaults(size_t(rig_.layout().Size()), 0.0);
  for (int k = 0; k < 3; ++k) defaults[size_t(rig_.layout().ScaleIndex() + k)] = 1.0;
  // 15 frames swimming along +x at 0.1 m/s, 6 frames seen by no camera,
  // then 20 frames 100 mm away, swimming on.
  const double step = 0.1 / 57.0;
  int trusted_after = 0, first_trusted_again = -1;  // frames ok after the fish reappeared
  double worst_mm = 0.0;
  for (int frame = 0; frame < 41; ++frame) {
    FishPose pose;
    pose.bend.assign(size_t(rig_.layout().num_bend), 0.0);
    pose.yaw = 0.2;
    pose.root_position = frame < 21 ? Eigen::Vector3d(0.12 + step * frame, 0.15, 0.025)
                                    : Eigen::Vector3d(0.16 + step * frame, 0.08, 0.022);
    const std::vector<FishObservation> observed =
        frame < 15 || frame >= 21 ? ObservedAt(pose) : std::vector<FishObservation>(2);
    const std::optional<FishTracker::Frame> result = tracker.Step({&top_, &front_}, observed, defaults);
    ASSERT_TRUE(result) << "frame " << frame;
    // Poses marked ok; depth_uncertain ones are honest about a depth these
    // views leave open (the fish is small in both).
    if (result->status != TrackStatus::kOk && result->status != TrackStatus::kReinitialised) continue;
    const double error_mm =
        1e3 * (Eigen::Vector3d(result->params[0], result->params[1], result->params[2]) - pose.root_position).norm();
    EXPECT_LT(error_mm, 1.0) << "frame " << frame << ", status " << TrackStatusName(result->status);
    if (frame >= 21) {
      worst_mm = std::max(worst_mm, error_mm);
      ++trusted_after;
      if (first_trusted_again < 0) first_trusted_again = frame;
    }
  }
  std::printf(
      "[ figures ] reappeared 100 mm away at frame 21: ok again at frame %d, %d of 20 frames ok after it, "
      "worst position error of those %.3f mm\n",
      first_trusted_again, trusted_after, worst_mm);
  EXPECT_GE(trusted_after, 5);
}

// A track coasts on its prediction only once it has started.
TEST_F(FishTrackerTest, NoViewBeforeAnyTrackIsNoFrame) {
  FishTracker tracker = MakeTracker();
  const std::vector<double> defaults(size_t(rig_.layout().Size()), 0.0);
  EXPECT_FALSE(tracker.Step({&top_}, {FishObservation{}}, defaults));
  EXPECT_FALSE(tracker.filter().initialized());
}

}  // namespace
}  // namespace fishmocap
