// fishmocap track --scene S --model M --masks CAM=DIR... [--refraction M] [--method M] [--bend-params K]
//                 [--estimate-size N] [--smooth] [--frames A:B] [--loss L] [--loss-scale PX]
//                 [--symmetric W] [--init-candidates N] [--init-step DEG] [--init-cache FILE]
//                 [--threads N] -o OUT
#include <memory>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/track_run.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {

void AddTrackCommand(CLI::App& app) {
  struct Args {
    TrackOptions options;
    std::vector<std::string> masks;
    std::string refraction = "exact", method = "fast", loss = "none", frames, output;
    double init_step_deg = InitialisationDatabaseOptions().yaw_step_deg;
  };
  auto args = std::make_shared<Args>();
  CLI::App* track = app.add_subcommand("track", "Fit the fish model to every frame of mask sequences");
  track->add_option("--scene", args->options.scene, "Scene file")->required();
  track->add_option("--model", args->options.model, "glTF model file or built-in species")->required();
  track->add_option("--model-forward", args->options.model_forward, "File axis pointing to the snout")
      ->capture_default_str();
  track->add_option("--model-up", args->options.model_up, "File axis pointing up")->capture_default_str();
  track->add_option("--masks", args->masks, "CAM=DIR: a camera's folder of mask images (repeat per camera)")
      ->required();
  track->add_option("--refraction", args->refraction, "exact, paper or none")
      ->check(CLI::IsMember({"exact", "paper", "none"}));
  track->add_option("--method", args->method, "fast (exact Jacobians) or paper (the reference as published)")
      ->check(CLI::IsMember({"fast", "paper"}));
  track->add_option("--bend-params", args->options.bend_params, "Lateral bend parameters K")->capture_default_str();
  track->add_option("--estimate-size", args->options.estimate_size, "Frames of the size pre-pass (0: off)");
  track->add_flag("--smooth", args->options.smooth, "Rauch-Tung-Striebel smoothing of the whole sequence");
  track->add_option("--frames", args->frames, "A:B, frames A (inclusive) to B (exclusive)");
  track->add_option("--loss", args->loss, "Robust loss of the contour residuals: none, huber or cauchy")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  track->add_option("--loss-scale", args->options.fit.comparator.loss_scale_px, "Scale of the robust loss, pixels")
      ->capture_default_str();
  track->add_option("--symmetric", args->options.fit.comparator.symmetric_weight,
                    "Weight of the symmetric (model to observed) term; 0: off")
      ->capture_default_str();
  track->add_option("--init-candidates", args->options.init_candidates,
                    "Initialisation database orientations fitted per initialisation; 0: the yaw x pitch grid only")
      ->capture_default_str();
  track->add_option("--init-step", args->init_step_deg,
                    "Yaw and pitch step of the initialisation database, degrees")
      ->capture_default_str();
  track->add_option("--init-cache", args->options.init_database_cache,
                    "File that keeps the initialisation database between runs (rebuilt when it does not match)");
  track->add_option("--threads", args->options.init_database.num_threads,
                    "Threads that build the initialisation database")
      ->capture_default_str();
  track->add_option("-o,--output", args->output, "Output folder")->required();
  track->callback([args, &app] {
    for (const std::string& mask : args->masks) {
      const size_t equals = mask.find('=');
      if (equals == std::string::npos || equals == 0 || equals + 1 == mask.size()) {
        FISHMOCAP_THROW("--masks '" << mask << "': expected CAM=DIR");
      }
      args->options.masks.emplace_back(mask.substr(0, equals), mask.substr(equals + 1));
    }
    if (!args->frames.empty()) {
      const size_t colon = args->frames.find(':');
      try {
        if (colon == std::string::npos) throw std::invalid_argument("no colon");
        args->options.first_frame = colon == 0 ? 0 : std::stoi(args->frames.substr(0, colon));
        args->options.last_frame = colon + 1 == args->frames.size() ? -1 : std::stoi(args->frames.substr(colon + 1));
      } catch (const std::exception&) {
        FISHMOCAP_THROW("--frames '" << args->frames << "': expected A:B");
      }
    }
    args->options.fit.refraction = ParseRefractionMethod(args->refraction);
    args->options.fit.method = ParseFitMethod(args->method);
    args->options.fit.comparator.loss = args->loss == "huber"    ? RobustLoss::kHuber
                                        : args->loss == "cauchy" ? RobustLoss::kCauchy
                                                                 : RobustLoss::kNone;
    args->options.init_database.yaw_step_deg = args->options.init_database.pitch_step_deg = args->init_step_deg;
    args->options.quiet = app.get_option("--quiet")->as<bool>();
    const TrackSummary summary = RunTrack(args->options, args->output);
    LogInfo("{} frames: {} ok, {} reinitialised, {} lost, {} without silhouette; fit {:.1f} frames/s; wrote {}",
            summary.num_frames, summary.num_ok, summary.num_reinitialised, summary.num_lost,
            summary.num_no_silhouette, summary.num_frames / std::max(summary.fit_seconds, 1e-9), args->output);
  });
}

}  // namespace fishmocap::cli
