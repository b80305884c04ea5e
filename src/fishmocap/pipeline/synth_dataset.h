// `fishmocap synth`: writes a synthetic dataset with exact ground truth.
#pragma once

#include <filesystem>
#include <map>
#include <string>

namespace fishmocap {

struct SynthOptions {
  std::string preset = "paper-dataset-1-small";  // a name of DatasetPresets()
  // The fish's model instead of the preset's species (a built-in species'
  // name or a glTF file in the default axes), scaled to the preset's length:
  // an individual unlike the template that a run fits. Empty = the preset's.
  std::string model;
  // Individuals of that model (--fish-shape ID=H,W,F): fish ID's body height
  // and width and every fin's extent as factors of the model's (FishShape,
  // uniform along the body; > 0), at the model's scale. The ground truth
  // holds each as gt/fish_<ID>.glb; the other fish are the model.
  struct FishShapeFactors {
    double height = 1.0, width = 1.0, fins = 1.0;
  };
  std::map<int, FishShapeFactors> fish_shapes;
  int frames = -1;                 // total frames including the fish-free leading ones; -1 = the preset's
  unsigned seed = 1;               // every random choice follows from it
  bool images = true;              // also photo-like images (images/<camera>/%06d.png)
  bool video = false;              // also encode the images as video/<camera>.mp4 (H.264; needs images)
  int mask_supersampling = 1;      // samples per pixel side for the binary masks
  bool antialiased_masks = false;  // also masks_aa/<camera>/%06d.png: coverage 0 … 255, 4×4 samples
  // Seeded mask degradations (degradations.h). When any is on, masks/ holds the
  // degraded masks that track reads and masks_clean/ the clean ones.
  double missing_fins = 0.0;  // probability that a frame's masks lose the fins (0 … 1)
  double jitter_px = 0.0;     // boundary jitter amplitude, pixels
  int holes = 0;              // holes per mask
  int blobs = 0;              // spurious blobs per mask
  // Calibration error (standard deviations): with any > 0, a seeded
  // scene_perturbed.json is written beside scene.json, for sensitivity runs.
  double scene_error_rotation_deg = 0.0;    // camera rotation, degrees
  double scene_error_translation_mm = 0.0;  // camera centre, mm per axis
  double scene_error_focal = 0.0;           // relative focal length error
  double scene_error_glass_mm = 0.0;        // glass thickness, mm
  double scene_error_water_mm = 0.0;        // water level, mm
  int num_threads = 2;                      // threads over frames; the output does not depend on it
  bool quiet = false;                       // no progress bar
  void Check() const;
  // Whether any mask degradation is on.
  bool Degraded() const;
};

// What was written.
struct SynthSummary {
  int num_frames = 0;
  int num_fish = 0;
  int num_cameras = 0;
  double seconds = 0.0;
};

// The file name of frame n in a dataset's image and mask folders: "%06d.png".
std::string DatasetFrameFileName(int frame);

// Writes into out_dir (created if missing):
//   scene.json, model.glb,
//   masks/<camera>/%06d.png            binary mask of all fish (0 or 255),
//   masks_per_fish/<camera>/<fish>/%06d.png,
//   images/<camera>/%06d.png           photo-like images (with options.images),
//   video/<camera>.mp4                 the same images as H.264 video (with options.video),
//   masks_aa/<camera>/%06d.png         anti-aliased coverage masks (with options.antialiased_masks),
//   masks_clean/<camera>/%06d.png      clean masks when a degradation is on,
//   scene_perturbed.json               the scene with seeded calibration errors (scene_error_*),
//   gt/params.csv, gt/joints.csv       (docs/file-formats.md; status "gt"),
//   gt/swim.csv                        frame,fish,tail_beat_hz: the generator's tail-beat frequency.
//   gt/fish_<id>.glb                   each fish of options.fish_shapes, its own model.
// Deterministic for a given seed. Throws fishmocap::Error on bad options or
// when a file cannot be written.
SynthSummary WriteSyntheticDataset(const SynthOptions& options, const std::filesystem::path& out_dir);

}  // namespace fishmocap
