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

}  // namespace

void SynthOptions::Check() const {
  FISHMOCAP_REQUIRE(frames == -1 || frames >= 1) << "--frames must be >= 1, got " << frames;
  FISHMOCAP_REQUIRE(mask_supersampling >= 1 && mask_supersampling <= 16)
      << "--mask-supersampling must be 1 … 16, got " << mask_supersampling;
  FISHMOCAP_REQUIRE(num_threads >= 1) << "--threads must be >= 1, got " << num_threads;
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
  // The model at the fish's true length, so that the ground-truth scale is 1.
  FishModel model = options.model.empty() ? PresetFishModel(preset) : FishModel();
  if (!options.model.empty()) {
    model = LoadModel(options.model);
    const std::array<Eigen::Vector3d, 2> bounds = model.Bounds();
    ScaleModel(preset.fish_length / (bounds[1].x() - bounds[0].x()), &model);
  }
  const FishRig rig = FullChainRig(model);
  const double scale = 1.0;
  SwimOptions swim;
  swim.frame_rate = preset.frame_rate;
  swim.interaction = preset.interaction;
  swim.seed = options.seed;
  if (preset.fish_length_spread > 0.0) {
    // Each fish's own size (DatasetPreset::fish_length_spread).
    std::mt19937 random(options.seed * 7919u + 17u);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (int fish = 0; fish < preset.num_fish; ++fish)
      swim.fish_sizes.push_back(1.0 + preset.fish_length_spread * unit(random));
  }
  const std::vector<FishMotion> motions = GenerateSwimming(rig, Eigen::Vector3d::Constant(scale), scene.tank,
                                                           preset.num_fish, num_frames - empty_frames, swim);

  std::error_code error;
  for (const SceneCamera& camera : scene.cameras) {
    std::filesystem::create_directories(out_dir / "masks" / camera.name, error);
    for (int fish = 0; fish < preset.num_fish; ++fish) {
      std::filesystem::create_directories(out_dir / "masks_per_fish" / camera.name / std::to_string(fish), error);
    }
    if (options.images) std::filesystem::create_directories(out_dir / "images" / camera.name, error);
    if (options.antialiased_masks) std::filesystem::create_directories(out_dir / "masks_aa" / camera.name, error);
    if (options.Degraded()) std::filesystem::create_directories(out_dir / "masks_clean" / camera.name, error);
  }
  std::filesystem::create_directories(out_dir / "gt", error);
  if (error) FISHMOCAP_THROW(out_dir.string() << ": cannot create the dataset folders (" << error.message() << ")");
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

  // Ground truth rows, in frame order.
  std::vector<FishFrameParams> params;
  std::vector<JointPosition> joints;
  for (int frame = empty_frames; frame < num_frames; ++frame) {
    for (int fish = 0; fish < preset.num_fish; ++fish) {
      const FishPose& pose = motions[fish].poses[frame - empty_frames];
      params.push_back({frame, fish, pose, 0.0, 0, TrackStatus::kGroundTruth});
      const std::vector<Eigen::Vector3d> positions = rig.JointPositions(pose);
      for (size_t j = 0; j < positions.size(); ++j) joints.push_back({frame, fish, model.joints[j].name, positions[j]});
    }
  }
  WriteParamsCsv(out_dir / "gt" / "params.csv", params);
  WriteJointsCsv(out_dir / "gt" / "joints.csv", joints);
  {
    // The generator's tail-beat frequency, for checking kinematics.
    std::ofstream swim(out_dir / "gt" / "swim.csv");
    swim << "frame,fish,tail_beat_hz\n";
    for (int frame = empty_frames; frame < num_frames; ++frame) {
      for (int fish = 0; fish < preset.num_fish; ++fish) {
        swim << frame << ',' << fish << ',' << motions[fish].tail_beat_hz[frame - empty_frames] << '\n';
      }
    }
    if (!swim) FISHMOCAP_THROW((out_dir / "gt" / "swim.csv").string() << ": cannot write");
  }

  // Masks, frame by frame; each worker has its own meshes and intersector.
  const TankMedia media(scene.tank);
  std::vector<Eigen::Vector3i> triangles;
  FishAppearance appearance;  // texture coordinates: the bind-space (body-frame) positions
  for (const Vertex& vertex : model.vertices) appearance.body_coordinates.push_back(vertex.position);
  for (const MeshGroup& group : model.groups) {
    triangles.insert(triangles.end(), group.triangles.begin(), group.triangles.end());
    appearance.fin_triangles.insert(appearance.fin_triangles.end(), group.triangles.size(),
                                    group.name == "body" ? 0 : 1);
  }
  std::vector<FishAppearance> appearances(preset.num_fish, appearance);
  for (int fish = 0; fish < preset.num_fish; ++fish) appearances[fish].pattern_seed = options.seed * 31 + fish;
  // The static part of each camera's photo, rendered once.
  PhotoRenderOptions photo;
  photo.num_threads = 1;
  photo.gravel = preset.gravel;
  if (!preset.gravel) photo.plain_floor_albedo = Eigen::Vector3d::Constant(preset.floor_albedo);
  photo.room_half_size = preset.room_half_size;
  std::vector<PhotoBackground> backgrounds;
  if (options.images) {
    for (const SceneCamera& camera : scene.cameras) backgrounds.emplace_back(media, camera, photo);
  }
  Progress progress("frames", num_frames, options.quiet);
  std::mutex progress_mutex;
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(0, num_frames, [&](int frame) {
      std::vector<TriangleMesh> meshes;
      if (frame >= empty_frames) {
        for (int fish = 0; fish < preset.num_fish; ++fish) {
          TriangleMesh mesh;
          rig.PoseVertices(motions[fish].poses[frame - empty_frames], &mesh.vertices);
          mesh.triangles = triangles;
          meshes.push_back(std::move(mesh));
        }
      }
      MeshIntersector intersector;
      intersector.SetMeshes(meshes);
      MaskRenderOptions render;
      render.supersampling = options.mask_supersampling;
      for (size_t c = 0; c < scene.cameras.size(); ++c) {
        const SceneCamera& camera = scene.cameras[c];
        if (options.images) {
          PhotoRenderOptions frame_photo = photo;
          frame_photo.noise_seed = options.seed * 1000003ull + frame * 7 + c;
          const std::vector<FishAppearance> shown(appearances.begin(), appearances.begin() + meshes.size());
          WriteImage(out_dir / "images" / camera.name / DatasetFrameFileName(frame),
                     RenderPhoto(media, camera, meshes, shown, intersector, frame_photo, &backgrounds[c]));
        }
        const RenderedMasks masks = RenderMasks(media, camera, intersector, render);
        Image8 all(masks.width, masks.height, 1);
        std::vector<Image8> per_fish(preset.num_fish, Image8(masks.width, masks.height, 1));
        for (size_t i = 0; i < masks.fish_id.size(); ++i) {
          if (masks.fish_id[i] == 0) continue;
          all.data[i] = 255;
          per_fish[masks.fish_id[i] - 1].data[i] = 255;
        }
        if (options.antialiased_masks) {
          MaskRenderOptions antialiased;
          antialiased.supersampling = 4;
          Image8 coverage(masks.width, masks.height, 1);
          coverage.data = RenderMasks(media, camera, intersector, antialiased).coverage;
          WriteImage(out_dir / "masks_aa" / camera.name / DatasetFrameFileName(frame), coverage);
        }
        if (options.Degraded()) {
          WriteImage(out_dir / "masks_clean" / camera.name / DatasetFrameFileName(frame), all);
          // Fins lost from the segmentation, then boundary and blob damage.
          FinDropoutOptions dropout;
          dropout.frame_probability = options.missing_fins;
          dropout.seed = options.seed;
          MeshIntersector degraded_intersector;
          degraded_intersector.SetMeshes(MeshesWithMissingFins(
              meshes, std::vector<std::vector<uint8_t>>(meshes.size(), appearance.fin_triangles), dropout, frame));
          std::vector<uint8_t> degraded = RenderMasks(media, camera, degraded_intersector, render).fish_id;
          MaskDegradationOptions damage;
          damage.jitter_amplitude = options.jitter_px;
          damage.num_holes = options.holes;
          damage.num_blobs = options.blobs;
          damage.seed = options.seed * 7919 + c;
          all.data = DegradeMask(degraded, masks.width, masks.height, damage, frame);
        }
        WriteImage(out_dir / "masks" / camera.name / DatasetFrameFileName(frame), all);
        for (int fish = 0; fish < preset.num_fish; ++fish) {
          WriteImage(out_dir / "masks_per_fish" / camera.name / std::to_string(fish) / DatasetFrameFileName(frame),
                     per_fish[fish]);
        }
      }
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress.Advance();
    });
  });
  progress.Finish();
  if (options.video) {
    std::filesystem::create_directories(out_dir / "video", error);
    for (const SceneCamera& camera : scene.cameras) {
      VideoWriter writer(out_dir / "video" / (camera.name + ".mp4"), camera.pinhole.width(), camera.pinhole.height(),
                         preset.frame_rate);
      for (int frame = 0; frame < num_frames; ++frame) {
        writer.Write(ReadImage(out_dir / "images" / camera.name / DatasetFrameFileName(frame), 3));
      }
    }
  }
  return {num_frames, preset.num_fish, static_cast<int>(scene.cameras.size()), timer.ElapsedSeconds()};
}

}  // namespace fishmocap
