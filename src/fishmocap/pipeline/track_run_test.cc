#include "fishmocap/pipeline/track_run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "fishmocap/fit/ray_traced_contours.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/model/species.h"
#include "fishmocap/pipeline/synth_dataset.h"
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

// --estimate-shape with two fish of different shapes (fish 1 of the dataset
// is an individual: body 20 % higher and 15 % narrower, fins 25 % larger):
// each track's recovered factors lie nearer its own fish's truth than the
// other fish's, and within 5 % (profiles) and 12 % (fins: the small
// pectoral fins come out 7 to 11 % large for either fish, as for one fish
// alone) of it; each fish's model is written as fish_<id>.glb, skinned like
// the template.
TEST(RunTrack, EachFishHasItsOwnShape) {
  testing::TempDir dir;
  SynthOptions synth;
  synth.preset = "paper-dataset-2-apart";
  synth.frames = 35;  // 10 fish-free
  synth.images = false;
  synth.quiet = true;
  synth.fish_shapes[1] = {1.2, 0.85, 1.25};
  WriteSyntheticDataset(synth, dir / "data");
  TrackOptions options;
  options.inputs.scene = dir / "data" / "scene.json";
  options.inputs.model = (dir / "data" / "model.glb").string();
  for (const std::string camera : {"front", "top"})
    options.inputs.masks.emplace_back(camera, dir / "data" / "masks" / camera);
  options.shoal.num_fish = 2;
  options.fish_model.estimate_shape = 25;
  options.tracking.fish.init_database_cache.clear();
  options.outputs.quiet = true;
  const TrackSummary summary = RunTrack(options, dir / "out");
  ASSERT_EQ(summary.shapes.size(), 2u);
  // Track id → dataset fish: the nearest root in the first frame that has both.
  const std::vector<FishFrameParams> truth = ReadParamsCsv(dir / "data" / "gt" / "params.csv");
  const std::vector<FishFrameParams> fitted = ReadParamsCsv(dir / "out" / "params.csv");
  const int frame = fitted.front().frame;
  auto root = [frame](const std::vector<FishFrameParams>& rows, int fish) {
    for (const FishFrameParams& row : rows) {
      if (row.frame == frame && row.fish == fish) return row.pose.root_position;
    }
    return Eigen::Vector3d(Eigen::Vector3d::Constant(1e9));
  };
  const bool swapped = (root(fitted, 0) - root(truth, 1)).norm() < (root(fitted, 0) - root(truth, 0)).norm();
  const FishModel model = LoadModel(options.inputs.model);
  FishShape plain = FishShape::Identity(model), individual = plain;
  individual.height.assign(kShapeStations, 1.2);
  individual.width.assign(kShapeStations, 0.85);
  individual.fins.assign(individual.fins.size(), 1.25);
  for (int track = 0; track < 2; ++track) {
    ASSERT_TRUE(summary.shapes[size_t(track)]) << "track " << track;
    const ShapeEstimate& estimate = *summary.shapes[size_t(track)];
    const bool is_individual = (track == 1) != swapped;
    const std::vector<double> own = (is_individual ? individual : plain).Factors();
    const std::vector<double> other = (is_individual ? plain : individual).Factors();
    const std::vector<double> factors = estimate.shape.Factors();
    double own_distance = 0.0, other_distance = 0.0;
    for (size_t k = 0; k < factors.size(); ++k) {
      own_distance += std::pow(factors[k] - own[k], 2);
      other_distance += std::pow(factors[k] - other[k], 2);
      const bool fin = int(k) >= 2 * kShapeStations;
      std::printf("[ figures ] track %d (%s): %s %.3f (truth %.3f)\n", track,
                  is_individual ? "the individual" : "the template", estimate.shape.FactorName(int(k)).c_str(),
                  factors[k], own[k]);
      if (estimate.observable[k]) {
        EXPECT_NEAR(factors[k] / own[k], 1.0, fin ? 0.12 : 0.05) << estimate.shape.FactorName(int(k));
      }
    }
    EXPECT_LT(std::sqrt(own_distance), 0.5 * std::sqrt(other_distance)) << "track " << track;
    EXPECT_NEAR(estimate.scale, 1.0, 0.03) << "track " << track;
    const FishModel written = LoadModel((dir / "out" / ("fish_" + std::to_string(track) + ".glb")).string());
    EXPECT_EQ(written.vertices.size(), model.vertices.size());
    EXPECT_EQ(written.joints.size(), model.joints.size());
    const BodyProfile profile = MeasureBodyProfile(written), template_profile = MeasureBodyProfile(model);
    EXPECT_NEAR(profile.width[2] / template_profile.width[2], estimate.shape.width[2] * estimate.scale, 0.02);
  }
  EXPECT_EQ(summary.shape->shape.Factors(), summary.shapes[0]->shape.Factors());
  EXPECT_NE(testing::ReadText(dir / "out" / "summary.json").find("\"shapes\""), std::string::npos);
  for (const FishFrameParams& row : fitted) EXPECT_EQ(row.pose.scale, Eigen::Vector3d::Ones()) << "frame " << row.frame;
}

}  // namespace
// A molly narrower than the template (every width station 0.8 of the
// female's), rendered from its own model (ray-traced masks, synth), tracked
// with the built-in female, whose size the pre-pass finds too: the shape
// comes out at the individual's, every station of the profile within 5 %
// (the snout's width with it: there the projected Jᵀr points the wrong way,
// docs/validation.md, "The shape pass's gradient").
TEST(RunTrack, ANarrowerIndividualHasItsOwnWidthAtEveryStation) {
  testing::TempDir dir;
  FishModel narrow = MakeSpeciesModel("sailfin_molly_female");
  FishShape shape = FishShape::Identity(narrow);
  shape.width.assign(kShapeStations, 0.8);
  WriteGltf(ApplyShape(narrow, shape), dir / "narrow.glb");
  SynthOptions synth;
  synth.preset = "paper-dataset-1";
  synth.model = (dir / "narrow.glb").string();
  synth.frames = 60;
  synth.images = false;
  synth.quiet = true;
  WriteSyntheticDataset(synth, dir / "data");
  TrackOptions options;
  options.inputs.scene = dir / "data" / "scene.json";
  options.inputs.model = "sailfin_molly_female";
  for (const std::string camera : {"front", "top"})
    options.inputs.masks.emplace_back(camera, dir / "data" / "masks" / camera);
  options.fish_model.estimate_shape = 30;
  options.tracking.fish.init_database_cache.clear();
  options.outputs.quiet = true;
  const TrackSummary summary = RunTrack(options, dir / "out");
  ASSERT_TRUE(summary.shape);
  const FishShape& estimate = summary.shape->shape;
  for (int s = 0; s < kShapeStations; ++s) {
    std::printf("[ figures ] station %d: height %.3f (truth 1), width %.3f (truth 0.8)\n", s,
                estimate.height[size_t(s)], estimate.width[size_t(s)]);
    EXPECT_NEAR(estimate.height[size_t(s)], 1.0, 0.05) << "station " << s;
    EXPECT_NEAR(estimate.width[size_t(s)], 0.8, 0.05 * 0.8) << "station " << s;
  }
}

}  // namespace fishmocap
