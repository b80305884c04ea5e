// The initialisation database against ground truth: ray-traced masks (synth)
// of known poses, whose yaw the database and the fits from its candidates
// must recover; the shape features against the closed-form support function
// of an ellipse.
#include "fishmocap/fit/initialisation_database.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "fishmocap/fit/ray_traced_contours.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/swim_motion.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// |a − b| of two angles, wrapped to [0, π].
double AngleDifference(double a, double b) { return std::abs(std::remainder(a - b, 2.0 * kPi)); }

// The paper-dataset-1 scene (1920×1080, front and top cameras), the
// female molly at its preset length on its full joint chain, swimming poses of the
// preset's motion, and a database built with the root at the water's centre.
struct DatabaseScene {
  Scene scene;
  FishModel model;
  std::unique_ptr<FishRig> rig;
  std::unique_ptr<ContourExtractor> extractor;
  std::vector<RefractiveCamera> cameras;
  std::vector<FishPose> swim_poses;
  Eigen::Vector3d reference;
  std::unique_ptr<InitialisationDatabase> database;
};

const DatabaseScene& TheDatabaseScene() {
  static const DatabaseScene* setup = [] {
    auto* s = new DatabaseScene;
    const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1");
    s->scene = PresetScene(preset);
    s->model = MakeSpeciesModel(preset.species);
    RigOptions rig_options;  // the full chain, as the ground truth
    rig_options.num_bend = int(FishRig(s->model).chain().size()) - 1;
    s->rig = std::make_unique<FishRig>(s->model, rig_options);
    s->extractor = std::make_unique<ContourExtractor>(s->model);
    for (int c = 0; c < int(s->scene.cameras.size()); ++c) s->cameras.push_back(s->scene.MakeRefractiveCamera(c));
    const std::array<Eigen::Vector3d, 2> bounds = s->model.Bounds();
    const Eigen::Vector3d scale = Eigen::Vector3d::Constant(preset.fish_length / (bounds[1].x() - bounds[0].x()));
    SwimOptions swim;
    swim.frame_rate = preset.frame_rate;
    swim.seed = 11;
    s->swim_poses = GenerateSwimming(*s->rig, scale, s->scene.tank, 1, 400, swim)[0].poses;
    s->reference = s->scene.tank.WaterVolume().center();
    InitialisationDatabaseOptions options;
    options.pitch_step_deg = 5.0;
    options.pitch_limit_deg = 40.0;
    options.num_threads = 2;
    s->database = std::make_unique<InitialisationDatabase>(
        *s->rig, *s->extractor, std::vector<const RefractiveCamera*>{&s->cameras[0], &s->cameras[1]}, s->reference,
        scale, options);
    return s;
  }();
  return *setup;
}

// Swimming pose i (of 8, spread over the motion) turned to yaw 17° + 45° i,
// its root moved to at least 30 mm (more than half the fish's length) from
// every face of the water, so that the turned fish stays in it.
FishPose TestPose(const DatabaseScene& setup, int i) {
  FishPose pose = setup.swim_poses[size_t(i) * (setup.swim_poses.size() / 8)];
  pose.yaw = Radians(17.0 + 45.0 * i);
  const Eigen::AlignedBox3d water = setup.scene.tank.WaterVolume();
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.03);
  pose.root_position = pose.root_position.cwiseMax(water.min() + margin).cwiseMin(water.max() - margin);
  return pose;
}

// The start's parameters other than the orientation: the fish's scale, no bends.
std::vector<double> StartDefaults(const DatabaseScene& setup) {
  std::vector<double> defaults(setup.rig->layout().Size(), 0.0);
  for (int k = 0; k < 3; ++k) defaults[setup.rig->layout().ScaleIndex() + k] = setup.swim_poses[0].scale(k);
  return defaults;
}

// Poses of the database's own family (one of its bend values, the other
// parameters of a swimming pose) at off-grid orientations, at its reference
// position: the best entry is the nearest grid orientation.
TEST(InitialisationDatabase, Nominal) {
  const DatabaseScene& setup = TheDatabaseScene();
  EXPECT_EQ(setup.database->num_entries(), 180 * 17 * 3);
  const std::vector<double> bends = InitialisationDatabaseOptions().bend_values;
  const int num_bend = setup.rig->layout().num_bend;
  double worst = 0.0;
  for (int i = 0; i < 8; ++i) {
    FishPose pose = TestPose(setup, i);
    pose.root_position = setup.reference;
    pose.pitch = Radians(-30.0 + 8.3 * i);
    pose.bend.assign(num_bend, bends[i % bends.size()] / num_bend);
    const auto observed = RayTracedContours(setup.scene, setup.model, *setup.rig, pose);
    const std::vector<InitialisationCandidate> candidates = setup.database->Query(observed, 4, Radians(20.0));
    ASSERT_FALSE(candidates.empty());
    const double yaw_error = Degrees(AngleDifference(candidates[0].yaw, pose.yaw));
    std::printf(
        "[ figures ] database family at the reference position, yaw %.0f deg pitch %.1f deg: best entry "
        "yaw error %.2f deg, pitch error %.2f deg\n",
        Degrees(pose.yaw), Degrees(pose.pitch), yaw_error, Degrees(std::abs(candidates[0].pitch - pose.pitch)));
    worst = std::max(worst, yaw_error);
    EXPECT_LT(yaw_error, 4.0) << "pose " << i;
    EXPECT_DOUBLE_EQ(candidates[0].bend, bends[i % bends.size()]) << "pose " << i;
  }
  std::printf("[ figures ] database lookup: worst yaw error %.2f deg\n", worst);
}

// Swimming poses (bends of the whole chain) anywhere in the tank: the best
// entry is off by the change of perspective and the unlike bend, and the
// fits from the candidates remove that.
TEST(InitialisationDatabase, FitFromDatabaseRecoversYawAnywhereInTheTank) {
  const DatabaseScene& setup = TheDatabaseScene();
  FrameFitter fitter(*setup.rig, *setup.extractor, FitOptions());
  const std::vector<double> defaults = StartDefaults(setup);
  for (int i = 0; i < 8; ++i) {
    const FishPose pose = TestPose(setup, i);
    const auto observed = RayTracedContours(setup.scene, setup.model, *setup.rig, pose);
    const std::vector<InitialisationCandidate> candidates = setup.database->Query(observed, 4, Radians(20.0));
    ASSERT_FALSE(candidates.empty());
    // A start position off by about 4 mm, as the centroid rays give.
    const Eigen::Vector3d start = pose.root_position + Eigen::Vector3d(0.003, -0.002, 0.002);
    const FitResult fit = FitFromDatabase(*setup.database, MakeViews(setup.cameras, observed), start, defaults,
                                          /*max_candidates=*/4, /*min_separation=*/Radians(20.0), &fitter);
    ASSERT_NE(fit.status, FitStatus::kNoSilhouette);
    const double lookup_error = Degrees(AngleDifference(candidates[0].yaw, pose.yaw));
    const double fit_error = Degrees(AngleDifference(fit.params[PoseLayout::kYaw], pose.yaw));
    std::printf(
        "[ figures ] at (%.0f, %.0f, %.0f) mm, yaw %.0f deg: best entry yaw error %.2f deg; "
        "after the candidate fits %.3f deg, rms %.2f px\n",
        1e3 * pose.root_position.x(), 1e3 * pose.root_position.y(), 1e3 * pose.root_position.z(), Degrees(pose.yaw),
        lookup_error, fit_error, fit.rms_px);
    EXPECT_LT(fit_error, 4.0) << "pose " << i;
  }
}

// One view (the front camera) leaves the depth to the fish's apparent size:
// the start lies 30 mm off along the line of sight, as the middle of the tank
// does for a fish near a window. The fits from the candidates must still
// find the orientation (fitting everything from the wrong depth can turn the
// fish instead of moving it).
TEST(InitialisationDatabase, FitFromDatabaseOneViewStartAtTheWrongDepth) {
  const DatabaseScene& setup = TheDatabaseScene();
  FrameFitter fitter(*setup.rig, *setup.extractor, FitOptions());
  const std::vector<double> defaults = StartDefaults(setup);
  const RefractiveCamera& front = setup.cameras[0];
  for (int i = 0; i < 8; ++i) {
    const FishPose pose = TestPose(setup, i);
    std::vector<std::vector<Eigen::Vector2d>> observed = RayTracedContours(setup.scene, setup.model, *setup.rig, pose);
    observed[1].clear();
    Eigen::Vector3d to_camera;
    ASSERT_EQ(front.ViewingDirectionInWater(pose.root_position, RefractionMethod::kExact, &to_camera), Visibility::kOk);
    const Eigen::Vector3d line_of_sight = -to_camera;  // away from the camera, in the water
    const Eigen::Vector3d start = pose.root_position + 0.03 * line_of_sight;
    const FitResult fit = FitFromDatabase(*setup.database, {ViewObservation{&front, observed[0]}}, start, defaults,
                                          /*max_candidates=*/4, /*min_separation=*/Radians(20.0), &fitter);
    ASSERT_NE(fit.status, FitStatus::kNoSilhouette);
    const double yaw_error = Degrees(AngleDifference(fit.params[PoseLayout::kYaw], pose.yaw));
    const double depth_error = 1e3 * (Eigen::Vector3d(fit.params.data()) - pose.root_position).dot(line_of_sight);
    std::printf(
        "[ figures ] front view alone, yaw %.0f deg, start 30 mm deeper: yaw error %.2f deg, depth error "
        "%.2f mm, rms %.2f px\n",
        Degrees(pose.yaw), yaw_error, depth_error, fit.rms_px);
    // Within 20° of side-on (the front camera looks along world y), a turn
    // about the vertical changes the outline by 1 − cos of the angle only,
    // which the bends and the depth absorb (yaw 197° comes out 13.7° off at
    // the rms of the truth). Elsewhere the outline fixes the yaw.
    if (std::abs(std::sin(pose.yaw)) < std::sin(Radians(20.0))) continue;
    EXPECT_LT(yaw_error, 4.0) << "pose " << i;
  }
}

TEST(InitialisationDatabase, SingleViewQuery) {
  const DatabaseScene& setup = TheDatabaseScene();
  const FishPose pose = TestPose(setup, 2);
  std::vector<std::vector<Eigen::Vector2d>> observed = RayTracedContours(setup.scene, setup.model, *setup.rig, pose);
  observed[0].clear();  // the top camera alone
  const std::vector<InitialisationCandidate> candidates = setup.database->Query(observed, 3, Radians(20.0));
  ASSERT_EQ(candidates.size(), 3u);
  for (size_t i = 1; i < candidates.size(); ++i) {
    EXPECT_GE(candidates[i].feature_distance, candidates[i - 1].feature_distance);
  }
  EXPECT_TRUE(setup.database->Query({{}, {}}, 3, 0.1).empty());
  EXPECT_THROW(setup.database->Query({{}}, 3, 0.1), Error);
}

// Lazy rendering against every entry rendered (tile_deg 0): the same best
// entry for poses all round, from a fraction of the renders.
TEST(InitialisationDatabase, LazyFindsTheBestEntryOfTheFullGrid) {
  const DatabaseScene& setup = TheDatabaseScene();
  InitialisationDatabaseOptions options;  // the default grid, to ±40° of pitch
  options.pitch_limit_deg = 40.0;
  options.num_threads = 2;
  const std::vector<const RefractiveCamera*> cameras = {&setup.cameras[0], &setup.cameras[1]};
  const Eigen::Vector3d scale = setup.swim_poses[0].scale;
  const InitialisationDatabase lazy(*setup.rig, *setup.extractor, cameras, setup.reference, scale, options);
  options.tile_deg = 0.0;
  const InitialisationDatabase full(*setup.rig, *setup.extractor, cameras, setup.reference, scale, options);
  for (int i = 0; i < 8; ++i) {
    const auto observed = RayTracedContours(setup.scene, setup.model, *setup.rig, TestPose(setup, i));
    for (int view = -1; view < 2; ++view) {  // both views, then each alone
      std::vector<std::vector<Eigen::Vector2d>> shown = observed;
      if (view >= 0) shown[size_t(1 - view)].clear();
      const std::vector<InitialisationCandidate> from_lazy = lazy.Query(shown, 4, Radians(20.0));
      const std::vector<InitialisationCandidate> from_full = full.Query(shown, 4, Radians(20.0));
      ASSERT_FALSE(from_lazy.empty());
      ASSERT_FALSE(from_full.empty());
      EXPECT_EQ(from_lazy[0].yaw, from_full[0].yaw) << "pose " << i << " view " << view;
      EXPECT_EQ(from_lazy[0].pitch, from_full[0].pitch) << "pose " << i << " view " << view;
      EXPECT_EQ(from_lazy[0].bend, from_full[0].bend) << "pose " << i << " view " << view;
      if (i == 0 && view == -1) {
        std::printf("[ figures ] lazy database, first query: %d of %d entries x 2 cameras rendered\n",
                    lazy.num_rendered(), lazy.num_entries());
        EXPECT_LT(lazy.num_rendered(), full.num_rendered() / 6);
      }
    }
  }
  EXPECT_EQ(full.num_rendered(), 2 * full.num_entries());
  std::printf("[ figures ] lazy database, 24 queries all round: %d of %d entries x 2 cameras rendered\n",
              lazy.num_rendered(), lazy.num_entries());
}

// The cache keeps what was rendered: read back, it answers as the database
// it was written from and renders nothing more for the same query; it is
// not read for other views or other mesh groups.
TEST(InitialisationDatabase, CacheRoundTrip) {
  const DatabaseScene& setup = TheDatabaseScene();
  InitialisationDatabaseOptions options;
  options.yaw_step_deg = 10.0;
  options.pitch_step_deg = 20.0;
  const Eigen::Vector3d scale = setup.swim_poses[0].scale;
  const std::vector<const RefractiveCamera*> cameras = {&setup.cameras[0], &setup.cameras[1]};
  const std::vector<const RefractiveCamera*> swapped = {&setup.cameras[1], &setup.cameras[0]};
  const FishPose pose = TestPose(setup, 5);
  const auto observed = RayTracedContours(setup.scene, setup.model, *setup.rig, pose);
  const std::vector<std::vector<Eigen::Vector2d>> observed_swapped = {observed[1], observed[0]};
  const auto same = [](const std::vector<InitialisationCandidate>& a, const std::vector<InitialisationCandidate>& b) {
    if (a.size() != b.size() || a.empty()) return false;
    for (size_t i = 0; i < a.size(); ++i) {
      if (a[i].yaw != b[i].yaw || a[i].pitch != b[i].pitch || a[i].feature_distance != b[i].feature_distance) {
        return false;
      }
    }
    return true;
  };
  testing::TempDir dir;
  const std::filesystem::path cache = dir / "database.bin";
  const InitialisationDatabase written(*setup.rig, *setup.extractor, cameras, setup.reference, scale, options, cache);
  EXPECT_EQ(written.num_rendered(), 0);
  const std::vector<InitialisationCandidate> expected = written.Query(observed, 4, 0.1);
  written.WriteCache();
  ASSERT_TRUE(std::filesystem::exists(cache));
  const std::filesystem::file_time_type written_at = std::filesystem::last_write_time(cache);

  const InitialisationDatabase read(*setup.rig, *setup.extractor, cameras, setup.reference, scale, options, cache);
  EXPECT_EQ(read.num_rendered(), written.num_rendered());
  EXPECT_TRUE(same(read.Query(observed, 4, 0.1), expected));
  EXPECT_EQ(read.num_rendered(), written.num_rendered());
  read.WriteCache();  // nothing new: the file is left as it is
  EXPECT_EQ(std::filesystem::last_write_time(cache), written_at);

  // The other camera order has the same grid but other features: not read,
  // and rewritten with its own entries.
  const InitialisationDatabase fresh_swapped(*setup.rig, *setup.extractor, swapped, setup.reference, scale, options);
  const InitialisationDatabase other_views(*setup.rig, *setup.extractor, swapped, setup.reference, scale, options,
                                           cache);
  EXPECT_EQ(other_views.num_rendered(), 0);
  EXPECT_TRUE(same(other_views.Query(observed_swapped, 4, 0.1), fresh_swapped.Query(observed_swapped, 4, 0.1)));
  other_views.WriteCache();
  EXPECT_NE(std::filesystem::last_write_time(cache), written_at);
  // Other mesh groups render other contours: not read either.
  InitialisationDatabaseOptions body_only = options;
  body_only.groups = {"body"};
  const InitialisationDatabase fresh_body(*setup.rig, *setup.extractor, swapped, setup.reference, scale, body_only);
  EXPECT_FALSE(same(fresh_body.Query(observed_swapped, 4, 0.1), fresh_swapped.Query(observed_swapped, 4, 0.1)));
  const InitialisationDatabase other_groups(*setup.rig, *setup.extractor, swapped, setup.reference, scale, body_only,
                                            cache);
  EXPECT_EQ(other_groups.num_rendered(), 0);
  EXPECT_TRUE(same(other_groups.Query(observed_swapped, 4, 0.1), fresh_body.Query(observed_swapped, 4, 0.1)));
}

TEST(SilhouetteFeatures, MatchesTheSupportFunctionOfAnEllipse) {
  const double a = 40.0, b = 9.0, angle = 0.7;
  const Eigen::Vector2d centre(300.0, 120.0);
  for (const double scale : {1.0, 2.5}) {
    std::vector<Eigen::Vector2d> points;
    for (int i = 0; i < 20000; ++i) {
      const double t = 2.0 * kPi * testing::Uniform(0.0, 1.0);  // uneven sampling
      const Eigen::Vector2d local(a * std::cos(t), b * std::sin(t));
      points.push_back(centre + scale * (Eigen::Rotation2Dd(angle) * local));
    }
    const int num_directions = 16;
    std::vector<double> features(num_directions);
    ASSERT_TRUE(SilhouetteFeatures(points, num_directions, features.data()));
    std::vector<double> expected(num_directions);
    double mean = 0.0;
    for (int k = 0; k < num_directions; ++k) {
      const double theta = 2.0 * kPi * k / num_directions - angle;
      expected[k] = std::hypot(a * std::cos(theta), b * std::sin(theta));
      mean += expected[k] / num_directions;
    }
    for (int k = 0; k < num_directions; ++k) EXPECT_NEAR(features[k], expected[k] / mean, 2e-3) << k;
  }
  std::vector<double> features(16);
  EXPECT_FALSE(SilhouetteFeatures({{1.0, 1.0}, {2.0, 2.0}}, 16, features.data()));
}

TEST(InitialisationDatabaseOptions, InvalidOptionsThrow) {
  const auto invalid = [](auto change) {
    InitialisationDatabaseOptions options;
    change(options);
    return options;
  };
  EXPECT_NO_THROW(InitialisationDatabaseOptions().Check());
  EXPECT_THROW(invalid([](auto& o) { o.yaw_step_deg = 0; }).Check(), Error);
  EXPECT_THROW(invalid([](auto& o) { o.pitch_limit_deg = 90; }).Check(), Error);
  EXPECT_THROW(invalid([](auto& o) { o.bend_values.clear(); }).Check(), Error);
  EXPECT_THROW(invalid([](auto& o) { o.num_directions = 18; }).Check(), Error);
  EXPECT_THROW(invalid([](auto& o) { o.tile_deg = -1; }).Check(), Error);
  EXPECT_THROW(invalid([](auto& o) { o.tiles_per_query = 0; }).Check(), Error);
  EXPECT_THROW(invalid([](auto& o) { o.num_threads = 0; }).Check(), Error);
}

}  // namespace
}  // namespace fishmocap
