// fishmocap synth --preset NAME [--model M] [--fish-shape ID=H,W,F]... [--frames N] [--seed N] [--no-images] -o DIR
#include <iostream>
#include <memory>
#include <sstream>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/synth_dataset.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {

void AddSynthCommand(CLI::App& app) {
  struct Args {
    SynthOptions options;
    std::string output;
    bool no_images = false;
    bool list = false;
    std::vector<std::string> fish_shapes;  // ID=H,W,F
  };
  auto args = std::make_shared<Args>();
  CLI::App* synth = app.add_subcommand("synth", "Write a synthetic dataset with exact ground truth");
  synth->add_option("--preset", args->options.preset, "Dataset preset (see --list)");
  synth->add_flag("--list", args->list, "List the presets and exit");
  synth->add_option("--model", args->options.model,
                    "The fish's model instead of the preset's species: a species name or a glTF file, scaled to the "
                    "preset's length");
  synth->add_option("--fish-shape", args->fish_shapes,
                    "Fish ID as an individual of the model: ID=H,W,F, the factors of its body's height and width and "
                    "of its fins' extent (repeatable)");
  synth->add_option("--frames", args->options.frames, "Total frames, including the fish-free leading ones");
  synth->add_option("--seed", args->options.seed, "Random seed");
  synth->add_flag("--no-images", args->no_images, "Write masks and ground truth only");
  synth->add_flag("--video", args->options.video, "Also encode the images as video/<camera>.mp4 (H.264)");
  synth->add_option("--mask-supersampling", args->options.mask_supersampling, "Samples per pixel side for masks");
  synth->add_flag("--antialiased-masks", args->options.antialiased_masks, "Also masks_aa/: 4x4-supersampled coverage");
  synth->add_option("--missing-fins", args->options.missing_fins, "Probability that a frame's masks lose the fins");
  synth->add_option("--jitter", args->options.jitter_px, "Mask boundary jitter amplitude, pixels");
  synth->add_option("--holes", args->options.holes, "Holes per mask");
  synth->add_option("--blobs", args->options.blobs, "Spurious blobs per mask");
  synth->add_option("--scene-error-rotation", args->options.scene_error_rotation_deg,
                    "Calibration error for scene_perturbed.json: camera rotation sigma, degrees");
  synth->add_option("--scene-error-translation", args->options.scene_error_translation_mm,
                    "Camera centre sigma per axis, mm");
  synth->add_option("--scene-error-focal", args->options.scene_error_focal, "Relative focal length sigma");
  synth->add_option("--scene-error-glass", args->options.scene_error_glass_mm, "Glass thickness sigma, mm");
  synth->add_option("--scene-error-water", args->options.scene_error_water_mm, "Water level sigma, mm");
  synth->add_option("--threads", args->options.num_threads, "Threads");
  synth->add_option("-o,--output", args->output, "Output folder");
  synth->callback([args, &app] {
    if (args->list) {
      for (const DatasetPreset& preset : DatasetPresets())
        std::cout << preset.name << ": " << preset.description << "\n";
      return;
    }
    if (args->output.empty()) throw CLI::RequiredError("--output");
    args->options.images = !args->no_images;
    for (const std::string& text : args->fish_shapes) {
      std::istringstream stream(text);
      int fish = -1;
      SynthOptions::FishShapeFactors factors;
      char equals = 0, comma_1 = 0, comma_2 = 0;
      if (!(stream >> fish >> equals >> factors.height >> comma_1 >> factors.width >> comma_2 >> factors.fins) ||
          equals != '=' || comma_1 != ',' || comma_2 != ',' || !stream.eof()) {
        throw CLI::ValidationError("--fish-shape", "expected ID=H,W,F (e.g. 1=1.2,0.85,1.25), got '" + text + "'");
      }
      args->options.fish_shapes[fish] = factors;
    }
    args->options.quiet = app.get_option("--quiet")->as<bool>();
    const SynthSummary summary = WriteSyntheticDataset(args->options, args->output);
    LogInfo("wrote {} frames of {} fish in {} cameras to {} in {:.1f} s", summary.num_frames, summary.num_fish,
            summary.num_cameras, args->output, summary.seconds);
  });
}

}  // namespace fishmocap::cli
