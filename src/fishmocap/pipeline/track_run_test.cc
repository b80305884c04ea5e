#include "fishmocap/pipeline/track_run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "fishmocap/fit/ray_traced_contours.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The filter's time step: --fps first, then the videos' own rate, then 57.
// The per-user initialisation cache: in $FISHMOCAP_CACHE_DIR, the same file
// for the same inputs, another when the scene's contents, the cameras or the
// grid change.
TEST(DefaultInitialisationCache, NamedByWhatTheDatabaseDependsOn) {
  testing::TempDir dir;
  ::setenv("FISHMOCAP_CACHE_DIR", dir.path().c_str(), 1);
  testing::WriteFile(dir / "scene.json", "{\"a\": 1}");
  TrackOptions options;
  options.inputs.scene = dir / "scene.json";
  options.inputs.model = "guppy";
  options.inputs.masks = {{"front", "masks/front"}, {"top", "masks/top"}};
  const std::filesystem::path first = DefaultInitialisationCache(options);
  EXPECT_EQ(first.parent_path(), dir.path());
  EXPECT_EQ(DefaultInitialisationCache(options), first);
  TrackOptions other_grid = options;
  other_grid.tracking.fish.init_database.yaw_step_deg = 3.0;
  EXPECT_NE(DefaultInitialisationCache(other_grid), first);
  TrackOptions one_camera = options;
  one_camera.inputs.masks.pop_back();
  EXPECT_NE(DefaultInitialisationCache(one_camera), first);
  testing::WriteFile(dir / "scene.json", "{\"a\": 2}");
  EXPECT_NE(DefaultInitialisationCache(options), first);
  ::unsetenv("FISHMOCAP_CACHE_DIR");
}

TEST(ResolveFrameRate, FpsThenTheVideosThenTheDefault) {
  TrackOptions options;
  EXPECT_EQ(ResolveFrameRate(options, {}), kDefaultFrameRate);
  EXPECT_EQ(ResolveFrameRate(options, {{"top", 30.0}, {"front", 29.97}}), 30.0);
  options.inputs.frame_rate = 120.0;
  EXPECT_EQ(ResolveFrameRate(options, {{"top", 30.0}}), 120.0);
  EXPECT_EQ(ResolveFrameRate(options, {}), 120.0);
}

TEST(ResolveFrameRate, ANegativeOrNonFiniteRateIsRejected) {
  TrackOptions options;
  options.inputs.masks = {{"top", "masks"}};
  options.inputs.frame_rate = -1.0;
  EXPECT_THROW(options.Check(), Error);
  options.inputs.frame_rate = std::numeric_limits<double>::infinity();
  EXPECT_THROW(options.Check(), Error);
  options.inputs.frame_rate = 0.0;
  EXPECT_NO_THROW(options.Check());
}

// The blob of a straight fish, ray-traced at the preset's size in the middle
// of the tank, along x or along y: its length over the model's projected
// length is 1 (within the pixel of the crack points), and half that for a
// model twice as long. The front view sees the whole fish broadside; the
// top view sees its body, but not the caudal fin, which stands edge-on to
// it (a mask sampled at pixel centres misses a fin of no thickness): its
// blob matches the body's length, 77 % of the whole.
TEST(BlobLengthRatio, AStraightFishAtItsTrueSizeIsOne) {
  const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1-small");
  const Scene scene = PresetScene(preset);
  const FishModel model = PresetFishModel(preset);
  const FishRig rig(model);
  const Eigen::Vector3d centre = scene.tank.WaterVolume().center();
  // The body's length (its largest mesh group), independently of track_run.
  const auto body =
      std::max_element(model.groups.begin(), model.groups.end(),
                       [](const MeshGroup& a, const MeshGroup& b) { return a.triangles.size() < b.triangles.size(); });
  double low = 1e9, high = -1e9;
  for (const Eigen::Vector3i& triangle : body->triangles) {
    for (int k = 0; k < 3; ++k) {
      low = std::min(low, model.vertices[size_t(triangle(k))].position.x());
      high = std::max(high, model.vertices[size_t(triangle(k))].position.x());
    }
  }
  const double body_length = high - low;
  for (const double yaw : {0.0, kPi / 2}) {
    FishPose pose;
    pose.root_position = centre;
    pose.yaw = yaw;
    pose.bend = {0.0};
    const std::vector<std::vector<Eigen::Vector2d>> contours = RayTracedContours(scene, model, rig, pose);
    for (size_t c = 0; c < scene.cameras.size(); ++c) {
      if (scene.cameras[c].name == "front" && yaw != 0.0) continue;  // end-on: foreshortened
      ObservedBlob blob;
      blob.points = contours[c];
      ASSERT_GT(blob.points.size(), 20u);
      const RefractiveCamera camera = scene.MakeRefractiveCamera(int(c));
      const bool top = scene.cameras[c].name == "top";
      const double ratio = BlobLengthRatio(blob, camera, centre, top ? body_length : preset.fish_length);
      std::printf("[ figures ] blob length ratio, %s view, yaw %.0f deg: %.4f\n", scene.cameras[c].name.c_str(),
                  Degrees(yaw), ratio);
      EXPECT_NEAR(ratio, 1.0, 0.04) << scene.cameras[c].name << " yaw " << yaw;
      EXPECT_NEAR(BlobLengthRatio(blob, camera, centre, 2.0 * (top ? body_length : preset.fish_length)), 0.5 * ratio,
                  0.01 * ratio);
    }
  }
}

TEST(SizeFromBlobs, TheNinetiethPercentileOfTheFiniteRatios) {
  std::vector<double> ratios;
  for (int i = 1; i <= 11; ++i) ratios.push_back(0.1 * i);  // 0.1 … 1.1
  ratios.push_back(std::nan(""));
  EXPECT_NEAR(SizeFromBlobs(ratios), 1.0, 1e-12);
  EXPECT_TRUE(std::isnan(SizeFromBlobs({})));
}

}  // namespace
}  // namespace fishmocap
