#include "fishmocap/pipeline/synth_dataset.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <random>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/imaging/video_io.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/degradations.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/synth/photo_renderer.h"
#include "fishmocap/synth/tank_corner_pixels.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/progress.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

// The rig that bends every chain joint (ground truth uses the full chain).
FishRig FullChainRig(const FishModel& model) {
  const FishRig probe(model);
  RigOptions options;
  options.num_bend = static_cast<int>(probe.chain().size()) - 1;
  return FishRig(model, options);
}

// The dataset's fish at its true length (the preset's), so that the
// ground-truth scale is 1: the preset's species, or options.model scaled.
FishModel DatasetModel(const SynthOptions& options, const DatasetPreset& preset) {
  if (options.model.empty()) return PresetFishModel(preset);
  FishModel model = LoadModel(options.model);
  ScaleModel(preset.fish_length / FishLength(model), &model);
  return model;
}

// The preset's swimming, with each fish's own size (DatasetPreset::fish_length_spread).
SwimOptions DatasetSwimOptions(const SynthOptions& options, const DatasetPreset& preset) {
  SwimOptions swim;
  swim.frame_rate = preset.frame_rate;
  swim.interaction = preset.interaction;
  swim.seed = options.seed;
  if (preset.fish_length_spread > 0.0) {
    std::mt19937 random(options.seed * 7919u + 17u);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (int fish = 0; fish < preset.num_fish; ++fish)
      swim.fish_sizes.push_back(1.0 + preset.fish_length_spread * unit(random));
  }
  return swim;
}

void CreateDatasetFolders(const SynthOptions& options, const Scene& scene, int num_fish,
                          const std::filesystem::path& out_dir) {
  std::error_code error;
  for (const SceneCamera& camera : scene.cameras) {
    std::filesystem::create_directories(out_dir / "masks" / camera.name, error);
    for (int fish = 0; fish < num_fish; ++fish) {
      std::filesystem::create_directories(out_dir / "masks_per_fish" / camera.name / std::to_string(fish), error);
    }
    if (options.images) std::filesystem::create_directories(out_dir / "images" / camera.name, error);
    if (options.antialiased_masks) std::filesystem::create_directories(out_dir / "masks_aa" / camera.name, error);
    if (options.Degraded()) std::filesystem::create_directories(out_dir / "masks_clean" / camera.name, error);
  }
  std::filesystem::create_directories(out_dir / "gt", error);
  if (error) FISHMOCAP_THROW(out_dir.string() << ": cannot create the dataset folders (" << error.message() << ")");
}

// scene.json, scene_perturbed.json (with a --scene-error-* option),
// model.glb, and gt/tank_points_<camera>.json for each camera above the water.
void WriteSceneAndModel(const SynthOptions& options, const Scene& scene, const FishModel& model,
                        const std::filesystem::path& out_dir) {
  WriteScene(scene, out_dir / "scene.json");
  SceneErrorOptions scene_error;
  scene_error.camera_rotation = Radians(options.scene_error_rotation_deg);
  scene_error.camera_translation = options.scene_error_translation_mm * 1e-3;
  scene_error.focal_length = options.scene_error_focal;
  scene_error.glass_thickness = options.scene_error_glass_mm * 1e-3;
  scene_error.water_level = options.scene_error_water_mm * 1e-3;
  scene_error.seed = options.seed;
  if (scene_error.camera_rotation > 0 || scene_error.camera_translation > 0 || scene_error.focal_length > 0 ||
      scene_error.glass_thickness > 0 || scene_error.water_level > 0) {
    WriteScene(PerturbScene(scene, scene_error), out_dir / "scene_perturbed.json");
  }
  WriteGltf(model, out_dir / "model.glb");
  // Where each camera above the water sees the tank's corners: the truth for
  // a camera from picked points (calibrate from-points).
  for (int c = 0; c < static_cast<int>(scene.cameras.size()); ++c) {
    const SceneCamera& camera = scene.cameras[c];
    if (camera.view_through != ViewThrough::kWaterSurface) continue;
    const std::filesystem::path path = out_dir / "gt" / ("tank_points_" + camera.name + ".json");
    std::ofstream stream(path);
    stream << TankPointPicksToJson(TankCornerPicks(scene, c, "images/" + camera.name + "/000000.png"));
    if (!stream) FISHMOCAP_THROW(path.string() << ": cannot write");
  }
}

// gt/params.csv and gt/joints.csv, in frame order, and gt/swim.csv.
// Fish f's joints are rigs[f]'s.
void WriteGroundTruth(const std::vector<FishRig>& rigs, const FishModel& model, const std::vector<FishMotion>& motions,
                      int empty_frames, int num_frames, const std::filesystem::path& out_dir) {
  const int num_fish = static_cast<int>(motions.size());
  std::vector<FishFrameParams> params;
  std::vector<JointPosition> joints;
  for (int frame = empty_frames; frame < num_frames; ++frame) {
    for (int fish = 0; fish < num_fish; ++fish) {
      const FishPose& pose = motions[fish].poses[frame - empty_frames];
      params.push_back({frame, fish, pose, 0.0, 0, TrackStatus::kGroundTruth});
      const std::vector<Eigen::Vector3d> positions = rigs[size_t(fish)].JointPositions(pose);
      for (size_t j = 0; j < positions.size(); ++j) joints.push_back({frame, fish, model.joints[j].name, positions[j]});
    }
  }
  WriteParamsCsv(out_dir / "gt" / "params.csv", params);
  WriteJointsCsv(out_dir / "gt" / "joints.csv", joints);
  // The generator's tail-beat frequency, for checking kinematics.
  std::ofstream swim(out_dir / "gt" / "swim.csv");
  swim << "frame,fish,tail_beat_hz\n";
  for (int frame = empty_frames; frame < num_frames; ++frame) {
    for (int fish = 0; fish < num_fish; ++fish) {
      swim << frame << ',' << fish << ',' << motions[fish].tail_beat_hz[frame - empty_frames] << '\n';
    }
  }
  if (!swim) FISHMOCAP_THROW((out_dir / "gt" / "swim.csv").string() << ": cannot write");
}

// Renders and writes the masks (and photos) of frames; holds what the
// frames share. Each call has its own meshes and intersector, so frames
// render in parallel. Fish f is posed with rigs[f] (individuals of `model`:
// its triangles, their vertices moved).
class DatasetFrameWriter {
 public:
  DatasetFrameWriter(const SynthOptions& options, const DatasetPreset& preset, const Scene& scene,
                     const FishModel& model, const std::vector<FishRig>& rigs, const std::vector<FishMotion>& motions,
                     int empty_frames, const std::filesystem::path& out_dir)
      : options_(options),
        scene_(scene),
        media_(scene.tank),
        rigs_(rigs),
        motions_(motions),
        num_fish_(preset.num_fish),
        empty_frames_(empty_frames),
        out_dir_(out_dir) {
    // Texture coordinates: the bind-space (body-frame) positions.
    for (const Vertex& vertex : model.vertices) appearance_.body_coordinates.push_back(vertex.position);
    for (const MeshGroup& group : model.groups) {
      triangles_.insert(triangles_.end(), group.triangles.begin(), group.triangles.end());
      appearance_.fin_triangles.insert(appearance_.fin_triangles.end(), group.triangles.size(),
                                       group.name == "body" ? 0 : 1);
    }
    appearances_.assign(num_fish_, appearance_);
    for (int fish = 0; fish < num_fish_; ++fish) appearances_[fish].pattern_seed = options.seed * 31 + fish;
    // The static part of each camera's photo, rendered once.
    photo_.num_threads = 1;
    photo_.gravel = preset.gravel;
    if (!preset.gravel) photo_.plain_floor_albedo = Eigen::Vector3d::Constant(preset.floor_albedo);
    photo_.room_half_size = preset.room_half_size;
    if (options.images) {
      for (const SceneCamera& camera : scene.cameras) backgrounds_.emplace_back(media_, camera, photo_);
    }
  }

  void WriteFrame(int frame) const {
    std::vector<TriangleMesh> meshes;
    if (frame >= empty_frames_) {
      for (int fish = 0; fish < num_fish_; ++fish) {
        TriangleMesh mesh;
        rigs_[size_t(fish)].PoseVertices(motions_[fish].poses[frame - empty_frames_], &mesh.vertices);
        mesh.triangles = triangles_;
        meshes.push_back(std::move(mesh));
      }
    }
    MeshIntersector intersector;
    intersector.SetMeshes(meshes);
    for (size_t c = 0; c < scene_.cameras.size(); ++c) WriteCameraFrame(frame, c, meshes, intersector);
  }

 private:
  // images/, masks_aa/, masks_clean/, masks/ and masks_per_fish/ of camera c.
  void WriteCameraFrame(int frame, size_t c, const std::vector<TriangleMesh>& meshes,
                        const MeshIntersector& intersector) const {
    MaskRenderOptions render;
    render.supersampling = options_.mask_supersampling;
    const SceneCamera& camera = scene_.cameras[c];
    const std::string file_name = DatasetFrameFileName(frame);
    if (options_.images) {
      PhotoRenderOptions frame_photo = photo_;
      frame_photo.noise_seed = options_.seed * 1000003ull + frame * 7 + c;
      const std::vector<FishAppearance> shown(appearances_.begin(), appearances_.begin() + meshes.size());
      WriteImage(out_dir_ / "images" / camera.name / file_name,
                 RenderPhoto(media_, camera, meshes, shown, intersector, frame_photo, &backgrounds_[c]));
    }
    const RenderedMasks masks = RenderMasks(media_, camera, intersector, render);
    Image8 all(masks.width, masks.height, 1);
    std::vector<Image8> per_fish(num_fish_, Image8(masks.width, masks.height, 1));
    for (size_t i = 0; i < masks.fish_id.size(); ++i) {
      if (masks.fish_id[i] == 0) continue;
      all.data[i] = 255;
      per_fish[masks.fish_id[i] - 1].data[i] = 255;
    }
    if (options_.antialiased_masks) {
      MaskRenderOptions antialiased;
      antialiased.supersampling = 4;
      Image8 coverage(masks.width, masks.height, 1);
      coverage.data = RenderMasks(media_, camera, intersector, antialiased).coverage;
      WriteImage(out_dir_ / "masks_aa" / camera.name / file_name, coverage);
    }
    if (options_.Degraded()) {
      WriteImage(out_dir_ / "masks_clean" / camera.name / file_name, all);
      // Fins lost from the segmentation, then boundary and blob damage.
      FinDropoutOptions dropout;
      dropout.frame_probability = options_.missing_fins;
      dropout.seed = options_.seed;
      MeshIntersector degraded_intersector;
      degraded_intersector.SetMeshes(MeshesWithMissingFins(
          meshes, std::vector<std::vector<uint8_t>>(meshes.size(), appearance_.fin_triangles), dropout, frame));
      std::vector<uint8_t> degraded = RenderMasks(media_, camera, degraded_intersector, render).fish_id;
      MaskDegradationOptions damage;
      damage.jitter_amplitude = options_.jitter_px;
      damage.num_holes = options_.holes;
      damage.num_blobs = options_.blobs;
      damage.seed = options_.seed * 7919 + c;
      all.data = DegradeMask(degraded, masks.width, masks.height, damage, frame);
    }
    WriteImage(out_dir_ / "masks" / camera.name / file_name, all);
    for (int fish = 0; fish < num_fish_; ++fish) {
      WriteImage(out_dir_ / "masks_per_fish" / camera.name / std::to_string(fish) / file_name, per_fish[fish]);
    }
  }

  const SynthOptions& options_;
  const Scene& scene_;
  const TankMedia media_;
  const std::vector<FishRig>& rigs_;  // per fish
  const std::vector<FishMotion>& motions_;
  const int num_fish_;
  const int empty_frames_;
  const std::filesystem::path out_dir_;
  std::vector<Eigen::Vector3i> triangles_;  // of every group, posed with each fish's vertices
  FishAppearance appearance_;               // with 1 for each fin triangle
  std::vector<FishAppearance> appearances_;  // per fish
  PhotoRenderOptions photo_;
  std::vector<PhotoBackground> backgrounds_;  // per camera, with options.images
};

// Per fish, the full-chain rig of its model: `model`, or for a fish of
// options.fish_shapes its individual, written as gt/fish_<id>.glb.
std::vector<FishRig> FishRigs(const SynthOptions& options, const FishModel& model, int num_fish,
                              const std::filesystem::path& out_dir) {
  FISHMOCAP_REQUIRE(options.fish_shapes.empty() || options.fish_shapes.rbegin()->first < num_fish)
      << "--fish-shape " << options.fish_shapes.rbegin()->first << ": the preset has fish 0 to " << num_fish - 1;
  std::vector<FishRig> rigs;
  for (int fish = 0; fish < num_fish; ++fish) {
    const auto found = options.fish_shapes.find(fish);
    if (found == options.fish_shapes.end()) {
      rigs.push_back(FullChainRig(model));
      continue;
    }
    FishShape shape = FishShape::Identity(model);
    shape.height.assign(kShapeStations, found->second.height);
    shape.width.assign(kShapeStations, found->second.width);
    shape.fins.assign(shape.fins.size(), found->second.fins);
    FishModel individual = ApplyShape(model, shape);
    individual.name = "fish_" + std::to_string(fish);
    WriteGltf(individual, out_dir / "gt" / ("fish_" + std::to_string(fish) + ".glb"));
    rigs.push_back(FullChainRig(individual));
  }
  return rigs;
}

// video/<camera>.mp4 from the images.
void WriteDatasetVideos(const Scene& scene, const DatasetPreset& preset, int num_frames,
                        const std::filesystem::path& out_dir) {
  std::error_code error;
  std::filesystem::create_directories(out_dir / "video", error);
  for (const SceneCamera& camera : scene.cameras) {
    VideoWriter writer(out_dir / "video" / (camera.name + ".mp4"), camera.pinhole.width(), camera.pinhole.height(),
                       preset.frame_rate);
    for (int frame = 0; frame < num_frames; ++frame) {
      writer.Write(ReadImage(out_dir / "images" / camera.name / DatasetFrameFileName(frame), 3));
    }
  }
}

}  // namespace

void SynthOptions::Check() const {
  FISHMOCAP_REQUIRE(frames == -1 || frames >= 1) << "--frames must be >= 1, got " << frames;
  FISHMOCAP_REQUIRE(mask_supersampling >= 1 && mask_supersampling <= 16)
      << "--mask-supersampling must be 1 … 16, got " << mask_supersampling;
  FISHMOCAP_REQUIRE(num_threads >= 1) << "--threads must be >= 1, got " << num_threads;
  for (const auto& [fish, factors] : fish_shapes) {
    FISHMOCAP_REQUIRE(fish >= 0) << "--fish-shape: the fish id must be >= 0, got " << fish;
    FISHMOCAP_REQUIRE(factors.height > 0 && factors.width > 0 && factors.fins > 0 && std::isfinite(factors.height) &&
                      std::isfinite(factors.width) && std::isfinite(factors.fins))
        << "--fish-shape " << fish << ": the factors must be > 0";
  }
  FISHMOCAP_REQUIRE(!video || images) << "--video encodes the images: drop --no-images";
  FISHMOCAP_REQUIRE(missing_fins >= 0 && missing_fins <= 1)
      << "--missing-fins is a probability, 0 … 1, got " << missing_fins;
  FISHMOCAP_REQUIRE(jitter_px >= 0 && holes >= 0 && blobs >= 0)
      << "--jitter, --holes and --blobs must be >= 0, got " << jitter_px << ", " << holes << ", " << blobs;
  FISHMOCAP_REQUIRE(scene_error_rotation_deg >= 0 && scene_error_translation_mm >= 0 && scene_error_focal >= 0 &&
                    scene_error_glass_mm >= 0 && scene_error_water_mm >= 0)
      << "the --scene-error-* options are standard deviations, >= 0";
}

bool SynthOptions::Degraded() const { return missing_fins > 0 || jitter_px > 0 || holes > 0 || blobs > 0; }

std::string DatasetFrameFileName(int frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", frame);
  return name;
}

SynthSummary WriteSyntheticDataset(const SynthOptions& options, const std::filesystem::path& out_dir) {
  options.Check();
  Timer timer;
  const DatasetPreset& preset = FindDatasetPreset(options.preset);
  const int num_frames = options.frames > 0 ? options.frames : preset.default_frames;
  const int empty_frames = std::min(preset.empty_leading_frames, num_frames - 1);
  const Scene scene = PresetScene(preset);
  const FishModel model = DatasetModel(options, preset);
  const FishRig rig = FullChainRig(model);
  const double scale = 1.0;
  const std::vector<FishMotion> motions =
      GenerateSwimming(rig, Eigen::Vector3d::Constant(scale), scene.tank, preset.num_fish, num_frames - empty_frames,
                       DatasetSwimOptions(options, preset));

  CreateDatasetFolders(options, scene, preset.num_fish, out_dir);
  WriteSceneAndModel(options, scene, model, out_dir);
  const std::vector<FishRig> rigs = FishRigs(options, model, preset.num_fish, out_dir);
  WriteGroundTruth(rigs, model, motions, empty_frames, num_frames, out_dir);

  const DatasetFrameWriter writer(options, preset, scene, model, rigs, motions, empty_frames, out_dir);
  Progress progress("frames", num_frames, options.quiet);
  std::mutex progress_mutex;
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(0, num_frames, [&](int frame) {
      writer.WriteFrame(frame);
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress.Advance();
    });
  });
  progress.Finish();
  if (options.video) WriteDatasetVideos(scene, preset, num_frames, out_dir);
  return {num_frames, preset.num_fish, static_cast<int>(scene.cameras.size()), timer.ElapsedSeconds()};
}

}  // namespace fishmocap
