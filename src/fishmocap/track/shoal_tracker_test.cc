#include "fishmocap/track/shoal_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fishmocap/fit/ray_traced_contours.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {
namespace {

// The top view of paper-dataset-1-small (640×360, fish 5 cm long), with fish
// that swim level along x. Each fish's blob is its ray-traced silhouette
// (synth, independent of the fit's projection), so where a track ends up can
// be compared with where its fish is.
class ShoalTrackerTest : public ::testing::Test {
 protected:
  ShoalTrackerTest()
      : preset_(FindDatasetPreset("paper-dataset-1-small")),
        scene_(TopOnly(PresetScene(preset_))),
        model_(PresetFishModel(preset_)),
        rig_(model_, Bends(model_)),
        extractor_(model_),
        camera_(scene_.MakeRefractiveCamera(0)) {
    fish_options_.init_database.yaw_step_deg = fish_options_.init_database.pitch_step_deg = 15.0;
    options_.num_fish = 2;
  }

  static Scene TopOnly(Scene scene) {
    scene.cameras = {scene.cameras[size_t(scene.CameraIndex("top"))]};
    return scene;
  }
  static RigOptions Bends(const FishModel&) {
    RigOptions options;
    options.num_bend = 1;
    return options;
  }

  FishPose Pose(const Eigen::Vector3d& root, double yaw) const {
    FishPose pose;
    pose.root_position = root;
    pose.yaw = yaw;
    pose.bend = {0.0};
    return pose;
  }
  // The blob of a posed fish in the top view.
  ObservedBlob Blob(const FishPose& pose) const {
    ObservedBlob blob;
    blob.points = RayTracedContours(scene_, model_, rig_, pose).at(0);
    EXPECT_GT(blob.points.size(), 20u);
    Eigen::AlignedBox2d box;
    for (const Eigen::Vector2d& p : blob.points) box.extend(p);
    blob.min_u = int(std::ceil(box.min().x()));
    blob.min_v = int(std::ceil(box.min().y()));
    blob.max_u = int(std::floor(box.max().x()));
    blob.max_v = int(std::floor(box.max().y()));
    blob.area = int(0.5 * box.volume());
    return blob;
  }
  ShoalFrame Step(ShoalTracker* shoal, const std::vector<FishPose>& visible) {
    blobs_.clear();
    for (const FishPose& pose : visible) blobs_.push_back(Blob(pose));
    std::vector<double> defaults(size_t(rig_.layout().Size()), 0.0);
    for (int k = 0; k < 3; ++k) defaults[size_t(rig_.layout().ScaleIndex() + k)] = 1.0;
    return shoal->Step({{&camera_, &blobs_, true, {}}}, true, defaults, [](size_t, const FishTracker&) {});
  }
  std::unique_ptr<ShoalTracker> MakeShoal() {
    return std::make_unique<ShoalTracker>(options_, fish_options_, 57.0, preset_.fish_length,
                                          std::vector<FishModelRef>{{&rig_, &extractor_}}, FitOptions(), scene_.tank,
                                          &database_);
  }
  // The pixel distance between where a frame puts fish f and a pose.
  double PixelError(const ShoalFrame& frame, size_t f, const FishPose& truth) const {
    if (!frame.fish[f] || frame.fish[f]->params.empty()) return std::numeric_limits<double>::infinity();
    Eigen::Vector2d fitted, true_pixel;
    EXPECT_EQ(camera_.Project(Eigen::Vector3d(frame.fish[f]->params.data()), RefractionMethod::kExact, &fitted),
              Visibility::kOk);
    EXPECT_EQ(camera_.Project(truth.root_position, RefractionMethod::kExact, &true_pixel), Visibility::kOk);
    return (fitted - true_pixel).norm();
  }

  DatasetPreset preset_;
  Scene scene_;
  FishModel model_;
  FishRig rig_;
  ContourExtractor extractor_;
  RefractiveCamera camera_;
  FishTrackerOptions fish_options_;
  ShoalTrackerOptions options_;
  SharedInitialisationDatabase database_;
  std::vector<ObservedBlob> blobs_;
};

// Two fish pass each other in opposite directions, a body width and a half
// apart across their path: each id stays on the fish it started on.
TEST_F(ShoalTrackerTest, FishThatPassEachOtherKeepTheirIds) {
  const std::unique_ptr<ShoalTracker> shoal = MakeShoal();
  const Eigen::Vector3d centre = scene_.tank.WaterVolume().center();
  const double speed = 0.006;  // metres per frame
  std::vector<size_t> id_of_fish;
  for (int frame = 0; frame < 12; ++frame) {
    const double shift = speed * (frame - 6);
    const std::vector<FishPose> fish = {Pose(centre + Eigen::Vector3d(-shift, -0.006, 0), kPi),
                                        Pose(centre + Eigen::Vector3d(shift, 0.006, 0), 0.0)};
    const ShoalFrame result = Step(shoal.get(), fish);
    if (frame == 0) {
      // Which id took which fish.
      for (const FishPose& pose : fish) {
        id_of_fish.push_back(PixelError(result, 0, pose) < PixelError(result, 1, pose) ? 0 : 1);
      }
      ASSERT_NE(id_of_fish[0], id_of_fish[1]);
    }
    for (size_t k = 0; k < fish.size(); ++k) {
      EXPECT_LT(PixelError(result, id_of_fish[k], fish[k]), 2.0) << "frame " << frame << ", fish " << k;
      EXPECT_TRUE(HasTrustedPose(result.fish[id_of_fish[k]]->status)) << "frame " << frame;
    }
    EXPECT_TRUE(result.ended.empty()) << "frame " << frame;
  }
  EXPECT_EQ(shoal->phase(0), TrackPhase::kConfirmed);
  EXPECT_EQ(shoal->phase(1), TrackPhase::kConfirmed);
}

// A fish that no view shows for a while coasts; when a fish that no track
// follows appears far beyond its gate, the coasting track ends and its id
// starts again there, while the other id keeps its fish.
TEST_F(ShoalTrackerTest, ACoastingTrackReacquiresAFishNoTrackFollows) {
  const std::unique_ptr<ShoalTracker> shoal = MakeShoal();
  const Eigen::Vector3d centre = scene_.tank.WaterVolume().center();
  const FishPose still = Pose(centre + Eigen::Vector3d(-0.06, -0.05, 0.0), 0.0);
  const FishPose leaving = Pose(centre + Eigen::Vector3d(0.06, -0.05, 0.0), 0.0);
  ShoalFrame result;
  for (int frame = 0; frame < 4; ++frame) result = Step(shoal.get(), {still, leaving});
  const size_t other = PixelError(result, 0, leaving) < PixelError(result, 1, leaving) ? 0 : 1, kept = 1 - other;
  ASSERT_LT(PixelError(result, other, leaving), 2.0);
  // Gone for confirm_frames frames: coasting.
  for (int frame = 0; frame < options_.lifecycle.confirm_frames; ++frame) {
    result = Step(shoal.get(), {still});
    EXPECT_EQ(result.fish[other]->status, TrackStatus::kNoSilhouette);
  }
  EXPECT_EQ(shoal->phase(other), TrackPhase::kCoasting);
  // It reappears 15 cm away, beyond the gate (a fish length and 3σ of the
  // prediction), by the other fish's side.
  const FishPose back = Pose(centre + Eigen::Vector3d(-0.06, 0.04, 0.0), 0.0);
  result = Step(shoal.get(), {still, back});
  ASSERT_EQ(result.ended.size(), 1u);
  EXPECT_EQ(result.ended[0], std::make_pair(other, TrackEnd::kReacquired));
  EXPECT_LT(PixelError(result, other, back), 2.0);
  EXPECT_LT(PixelError(result, kept, still), 2.0);
  EXPECT_EQ(shoal->phase(other), TrackPhase::kTentative);
}

// A fish that is not there any more: its track coasts max_coast_frames
// frames, then ends; nothing else starts (no fish is free).
TEST_F(ShoalTrackerTest, ATrackWithoutItsFishEndsAfterItsLongestCoast) {
  options_.lifecycle.max_coast_frames = 3;
  const std::unique_ptr<ShoalTracker> shoal = MakeShoal();
  const Eigen::Vector3d centre = scene_.tank.WaterVolume().center();
  const FishPose still = Pose(centre + Eigen::Vector3d(-0.06, -0.04, 0.0), 0.0);
  const FishPose leaving = Pose(centre + Eigen::Vector3d(0.06, -0.04, 0.0), 0.0);
  ShoalFrame result;
  for (int frame = 0; frame < 4; ++frame) result = Step(shoal.get(), {still, leaving});
  const size_t other = PixelError(result, 0, leaving) < PixelError(result, 1, leaving) ? 0 : 1;
  for (int frame = 0; frame < 3; ++frame) {
    result = Step(shoal.get(), {still});
    EXPECT_TRUE(result.ended.empty()) << frame;
  }
  result = Step(shoal.get(), {still});
  ASSERT_EQ(result.ended.size(), 1u);
  EXPECT_EQ(result.ended[0], std::make_pair(other, TrackEnd::kCoasted));
  EXPECT_EQ(shoal->phase(other), TrackPhase::kEnded);
  EXPECT_FALSE(shoal->AllTracked());
  result = Step(shoal.get(), {still});
  EXPECT_FALSE(result.fish[other]);  // no track, and no free fish to start on
}

// Two individuals of one template, a slender one with small fins and a broad
// one with large fins, each id with its own model (as track
// --estimate-shape gives them), in both views of paper-dataset-1-small.
// Each view's blobs from one ray-traced mask (synth) of fish k, of
// fish[k]'s model and rig, at poses[k]: fish that overlap in a view merge
// into one blob there.
std::vector<std::vector<ObservedBlob>> RenderBlobs(const Scene& scene,
                                                   const std::vector<std::pair<const FishModel*, const FishRig*>>& fish,
                                                   const std::vector<FishPose>& poses) {
  std::vector<TriangleMesh> meshes(fish.size());
  for (size_t k = 0; k < fish.size(); ++k) {
    fish[k].second->PoseVertices(poses[k], &meshes[k].vertices);
    for (const MeshGroup& group : fish[k].first->groups) {
      if (group.enabled)
        meshes[k].triangles.insert(meshes[k].triangles.end(), group.triangles.begin(), group.triangles.end());
    }
  }
  MeshIntersector intersector;
  intersector.SetMeshes(meshes);
  std::vector<std::vector<ObservedBlob>> blobs;
  for (const SceneCamera& camera : scene.cameras) {
    const RenderedMasks masks = RenderMasks(TankMedia(scene.tank), camera, intersector, {});
    std::vector<uint8_t> binary(masks.fish_id.size());
    for (size_t i = 0; i < binary.size(); ++i) binary[i] = masks.fish_id[i] != 0 ? 255 : 0;
    blobs.push_back(ExtractObservedContours(binary.data(), masks.width, masks.height));
  }
  return blobs;
}

// They swim at each other along one line, meet head to head (one blob in
// each view), turn round and swim back the way they came. Each view's blobs
// come from one ray-traced mask of both fish.
class ShapeIdentityTest : public ::testing::Test {
 protected:
  ShapeIdentityTest()
      : preset_(FindDatasetPreset("paper-dataset-1-small")),
        scene_(PresetScene(preset_)),
        template_(PresetFishModel(preset_)),
        models_{Individual(template_, 0.8, 0.75), Individual(template_, 1.3, 1.35)},
        rigs_{FishRig(models_[0], OneBend()), FishRig(models_[1], OneBend())},
        extractors_{ContourExtractor(models_[0]), ContourExtractor(models_[1])} {
    for (size_t c = 0; c < scene_.cameras.size(); ++c) cameras_.push_back(scene_.MakeRefractiveCamera(c));
    fish_options_.init_database.yaw_step_deg = fish_options_.init_database.pitch_step_deg = 15.0;
    options_.num_fish = 2;
  }

  static RigOptions OneBend() {
    RigOptions options;
    options.num_bend = 1;
    return options;
  }
  // The template with its body's width and its fins scaled.
  static FishModel Individual(const FishModel& model, double width, double fins) {
    FishShape shape = FishShape::Identity(model);
    for (double& factor : shape.width) factor = width;
    for (double& factor : shape.fins) factor = fins;
    return ApplyShape(model, shape);
  }
  static FishPose Pose(const Eigen::Vector3d& root, double yaw) {
    FishPose pose;
    pose.root_position = root;
    pose.yaw = yaw;
    pose.bend = {0.0};
    return pose;
  }

  // One frame: fish k (0 slender, 1 broad) at poses[k]. Returns, for each
  // fish, the id whose root is nearest its true root.
  std::array<size_t, 2> Step(ShoalTracker* shoal, const std::array<FishPose, 2>& poses, int* exchanges) {
    blobs_ = RenderBlobs(scene_, {{&models_[0], &rigs_[0]}, {&models_[1], &rigs_[1]}}, {poses[0], poses[1]});
    std::vector<BlobView> views;
    for (size_t c = 0; c < cameras_.size(); ++c) views.push_back({&cameras_[c], &blobs_[c], true, {}});
    std::vector<double> defaults(size_t(rigs_[0].layout().Size()), 0.0);
    for (int k = 0; k < 3; ++k) defaults[size_t(rigs_[0].layout().ScaleIndex() + k)] = 1.0;
    const ShoalFrame result = shoal->Step(views, true, defaults, [](size_t, const FishTracker&) {});
    *exchanges += int(result.exchanged_by_shape.size());
    std::array<size_t, 2> nearest{};
    for (size_t k = 0; k < 2; ++k) {
      double best = std::numeric_limits<double>::infinity();
      for (size_t f = 0; f < 2; ++f) {
        if (!result.fish[f] || result.fish[f]->params.empty()) continue;
        const double distance = (Eigen::Vector3d(result.fish[f]->params.data()) - poses[k].root_position).norm();
        if (distance < best) {
          best = distance;
          nearest[k] = f;
        }
      }
    }
    return nearest;
  }

  // The encounter, frame by frame: per fish, the id nearest it. *parted:
  // the first frame after the last one with the fish in one blob in a view.
  std::vector<std::array<size_t, 2>> Encounter(int* exchanges, size_t* parted) {
    ShoalTracker shoal(options_, fish_options_, 57.0, preset_.fish_length,
                       {{&rigs_[0], &extractors_[0]}, {&rigs_[1], &extractors_[1]}}, FitOptions(), scene_.tank,
                       &database_);
    const Eigen::Vector3d centre = scene_.tank.WaterVolume().center();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
    const double speed = 0.003;                      // metres per frame
    const double meet = 0.55 * preset_.fish_length;  // root to root, head to head: the snouts overlap
    std::vector<std::array<FishPose, 2>> frames;
    for (int frame = 0; frame < 10; ++frame) {  // towards each other
      const double half = 0.5 * meet + speed * (9 - frame);
      frames.push_back({Pose(centre - half * x, 0.0), Pose(centre + half * x, kPi)});
    }
    for (int step = 1; step <= 4; ++step) {  // turning round where they met
      frames.push_back(
          {Pose(centre - 0.5 * meet * x, step * kPi / 4), Pose(centre + 0.5 * meet * x, kPi + step * kPi / 4)});
    }
    for (int frame = 1; frame <= 14; ++frame) {  // and back
      const double half = 0.5 * meet + speed * frame;
      frames.push_back({Pose(centre - half * x, kPi), Pose(centre + half * x, 0.0)});
    }
    std::vector<std::array<size_t, 2>> ids;
    *exchanges = 0;
    *parted = 0;
    for (const std::array<FishPose, 2>& poses : frames) {
      ids.push_back(Step(&shoal, poses, exchanges));
      bool merged = false;
      for (const std::vector<ObservedBlob>& blobs : blobs_) merged = merged || blobs.size() < 2;
      if (merged) *parted = ids.size();
    }
    return ids;
  }

  DatasetPreset preset_;
  Scene scene_;
  FishModel template_;
  std::array<FishModel, 2> models_;  // slender, broad
  std::array<FishRig, 2> rigs_;
  std::array<ContourExtractor, 2> extractors_;
  std::vector<RefractiveCamera> cameras_;
  FishTrackerOptions fish_options_;
  ShoalTrackerOptions options_;
  SharedInitialisationDatabase database_;
  std::vector<std::vector<ObservedBlob>> blobs_;
};

// By motion alone (no deviance drop is enough to exchange) each track goes
// on through the other fish and the ids swap; with the shapes, once the
// fish have parted in both views, id 0 (the slender fish's model) is on the
// slender fish and id 1 on the broad one, by their true roots.
TEST_F(ShapeIdentityTest, FishThatMeetAndTurnBackKeepTheirIdsByShape) {
  int exchanges = 0;
  size_t parted = 0;
  options_.shape_exchange_deviance = std::numeric_limits<double>::infinity();
  const std::vector<std::array<size_t, 2>> by_motion = Encounter(&exchanges, &parted);
  EXPECT_EQ(exchanges, 0);
  ASSERT_LT(parted, by_motion.size());
  ASSERT_NE(by_motion.front()[0], by_motion.front()[1]);
  for (size_t frame = parted; frame < by_motion.size(); ++frame) {
    EXPECT_NE(by_motion[frame][0], by_motion.front()[0]) << "frame " << frame << ": no case for the shapes";
  }

  options_.shape_exchange_deviance = ShoalTrackerOptions().shape_exchange_deviance;
  const std::vector<std::array<size_t, 2>> by_shape = Encounter(&exchanges, &parted);
  // While merged, a fish moved onto the part of the silhouettes that no fit
  // explains (step 5) may be exchanged back and forth; the ids it ends with are checked.
  EXPECT_GE(exchanges, 1);
  ASSERT_LT(parted, by_shape.size());
  for (size_t frame = parted; frame < by_shape.size(); ++frame) {
    EXPECT_EQ(by_shape[frame][0], 0u) << "frame " << frame;
    EXPECT_EQ(by_shape[frame][1], 1u) << "frame " << frame;
  }
}

// Two fish of one model swim side by side along x at one depth, apart
// across the tank: the top view shows two blobs, the front view one (the
// nearer fish hides the other). Then fish 0 rises by about half its body's
// height in one frame: in the front view the merged blob grows upwards, and
// the joint fit from the tracks' predictions leaves fish 0 partly on the
// other fish's silhouette, the part above unexplained; it takes frames to
// climb there. Moved onto the unexplained part (step 5 of
// shoal_tracker.h), fish 0 is where it is at once.
TEST(MergedSilhouetteTest, AFishFittedOntoAnothersPartMovesOntoWhatNoFishExplains) {
  const DatasetPreset preset = FindDatasetPreset("paper-dataset-1-small");
  const Scene scene = PresetScene(preset);
  const FishModel model = PresetFishModel(preset);
  RigOptions rig_options;
  rig_options.num_bend = 1;
  const FishRig rig(model, rig_options);
  const ContourExtractor extractor(model);
  std::vector<RefractiveCamera> cameras;
  for (size_t c = 0; c < scene.cameras.size(); ++c) cameras.push_back(scene.MakeRefractiveCamera(c));
  FishTrackerOptions fish_options;
  fish_options.init_database.yaw_step_deg = fish_options.init_database.pitch_step_deg = 15.0;
  SharedInitialisationDatabase database;
  const Eigen::Vector3d centre = scene.tank.WaterVolume().center();
  const double length = preset.fish_length;
  const auto pose = [](const Eigen::Vector3d& root) {
    FishPose pose;
    pose.root_position = root;
    pose.bend = {0.0};
    return pose;
  };
  // The error of id f's root from fish 0's true root in each frame after the rise, metres.
  const auto track = [&](double unexplained_share) {
    ShoalTrackerOptions options;
    options.num_fish = 2;
    options.unexplained_share = unexplained_share;
    ShoalTracker shoal(options, fish_options, 57.0, length, {{&rig, &extractor}}, FitOptions(), scene.tank, &database);
    std::vector<double> defaults(size_t(rig.layout().Size()), 0.0);
    for (int k = 0; k < 3; ++k) defaults[size_t(rig.layout().ScaleIndex() + k)] = 1.0;
    std::vector<double> errors;
    for (int frame = 0; frame < 12; ++frame) {
      const double rise = frame < 6 ? 0.0 : 0.12 * length;
      const Eigen::Vector3d along = 0.002 * frame * Eigen::Vector3d::UnitX();
      const std::vector<FishPose> poses = {pose(centre + along + Eigen::Vector3d(0.0, -0.3 * length, rise)),
                                           pose(centre + along + Eigen::Vector3d(0.0, 0.3 * length, 0.0))};
      std::vector<std::vector<ObservedBlob>> blobs = RenderBlobs(scene, {{&model, &rig}, {&model, &rig}}, poses);
      if (frame == 0) {
        EXPECT_EQ(blobs[size_t(scene.CameraIndex("front"))].size(), 1u);
        EXPECT_EQ(blobs[size_t(scene.CameraIndex("top"))].size(), 2u);
      }
      std::vector<BlobView> views;
      for (size_t c = 0; c < cameras.size(); ++c) views.push_back({&cameras[c], &blobs[c], true, {}});
      const ShoalFrame result = shoal.Step(views, true, defaults, [](size_t, const FishTracker&) {});
      if (frame < 6) continue;
      double error = std::numeric_limits<double>::infinity();
      for (size_t f = 0; f < 2; ++f) {
        if (!result.fish[f] || !HasTrustedPose(result.fish[f]->status)) continue;
        error = std::min(error, (Eigen::Vector3d(result.fish[f]->params.data()) - poses[0].root_position).norm());
      }
      errors.push_back(error);
    }
    return errors;
  };
  const std::vector<double> kept = track(1.0);
  EXPECT_GT(kept.front(), 0.01 * length) << "no case: the joint fit follows the rise at once on its own";
  const std::vector<double> moved = track(ShoalTrackerOptions().unexplained_share);
  for (size_t k = 0; k < moved.size(); ++k) EXPECT_LT(moved[k], 0.004 * length) << "frame " << 6 + k;
}

}  // namespace
}  // namespace fishmocap
