// fishmocap track --scene S --model M (--masks CAM=DIR | --video CAM=FILE | --images CAM=DIR)...
//                 [--offset CAM=N]... [--refraction M] [--method M] [--bend-params K|full] [--bend-prior DEG]
//                 [--estimate-size N] [--estimate-shape N]
//                 [--smooth | --no-smooth] [--frames A:B] [--background M] [--threshold T] [--empty-frames N]
//                 [--write-masks DIR] [--overlay DIR] [--loss L] [--loss-scale PX] [--size-uncertainty R]
//                 [--symmetric W] [--groups G,...] [--optional-groups G] [--init-candidates N] [--init-step DEG]
//                 [--init-cache FILE | --no-init-cache]
//                 [--threads N] -o OUT
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "fishmocap/cli/commands.h"
#include "fishmocap/fit/contour_residual.h"
#include "fishmocap/pipeline/track_run.h"
#include "fishmocap/pipeline/track_settings.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {

namespace {

// The parsed command line: the options RunTrack takes, the settings given as
// words, ranges and degrees (TrackSettings), and the CAM=VALUE flags.
struct TrackArgs {
  TrackOptions options;
  TrackSettings settings;  // the words, ranges and degrees, with their defaults
  std::vector<std::string> masks, videos, images, offsets;
  std::string output;
};

// --loss's words: auto and every RobustLoss's name.
std::vector<std::string> LossWords() {
  std::vector<std::string> words = {"auto"};
  for (const RobustLoss loss : kRobustLosses) words.push_back(RobustLossName(loss));
  return words;
}

// The scene, the model and one input per camera.
void AddInputFlags(CLI::App* track, const std::shared_ptr<TrackArgs>& args) {
  track->add_option("--scene", args->options.inputs.scene, "Scene file")->required();
  track->add_option("--model", args->options.inputs.model, "glTF model file or built-in species")->required();
  track->add_option("--model-forward", args->options.inputs.model_forward, "File axis pointing to the snout")
      ->capture_default_str();
  track->add_option("--model-up", args->options.inputs.model_up, "File axis pointing up")->capture_default_str();
  track->add_option("--masks", args->masks, "CAM=DIR: a camera's folder of mask images (repeat per camera)");
  track->add_option("--video", args->videos, "CAM=FILE: a camera's video (repeat per camera)");
  track->add_option("--images", args->images, "CAM=DIR: a camera's folder of images (repeat per camera)");
  track->add_option("--offset", args->offsets, "CAM=N: the camera's recording starts N frames before the others");
}

// How videos and images are segmented, and the segmentation's own outputs.
void AddSegmentationFlags(CLI::App* track, const std::shared_ptr<TrackArgs>& args) {
  track
      ->add_option("--background", args->settings.background,
                   "Background model for videos and images: median, mog2 or knn")
      ->capture_default_str();
  track
      ->add_option("--colour", args->settings.colour,
                   "Segment colour frames by every channel (colour), by brightness (luma), or auto: luma where it "
                   "finds what colour finds")
      ->capture_default_str();
  track
      ->add_option("--threshold", args->options.segmentation.segmenter.threshold,
                   "Foreground threshold, 8-bit levels of the largest channel difference (0: automatic from the noise)")
      ->check(Within(0, 254));
  track
      ->add_option("--empty-frames", args->options.segmentation.empty_leading_frames,
                   "Learn the background from these leading fish-free frames (0: sample the run)")
      ->check(AtLeast(0));
  track
      ->add_option("--full-frame-every", args->options.segmentation.segmenter.full_frame_every,
                   "Segment the whole frame every N frames, else windows around the fish")
      ->capture_default_str()
      ->check(AtLeast(1));
  track->add_option("--write-masks", args->options.outputs.write_masks,
                    "Write the segmentation to DIR/<camera>/%06d.png");
  track->add_option("--overlay", args->options.outputs.overlay,
                    "Write DIR/<camera>.mp4 with observed and fitted contours");
}

// The camera model and method of the fit, the model's bends and the pose priors.
void AddModelFitFlags(CLI::App* track, const std::shared_ptr<TrackArgs>& args) {
  track->add_option("--refraction", args->settings.refraction, "exact, paper or none")
      ->check(CLI::IsMember({"exact", "paper", "none"}));
  track->add_option("--method", args->settings.method, "fast (exact Jacobians) or paper (the reference as published)")
      ->check(CLI::IsMember({"fast", "paper"}));
  track
      ->add_option("--bend-params", args->settings.bend_params,
                   "Lateral bend parameters K (at most the chain's joints), or full (the whole chain)")
      ->default_str(std::to_string(kDefaultBendCount));
  track
      ->add_option("--bend-prior", args->settings.bend_prior_deg,
                   "Bend prior: a turn of DEG spread over the K joints is one standard deviation at each; 0: off")
      ->capture_default_str()
      ->check(AtLeast(0));
  track
      ->add_option("--pitch-prior", args->settings.pitch_prior_deg,
                   "Level-swimming prior: a pitch of DEG costs as much as a contour point 1 px off (0: off)")
      ->capture_default_str()
      ->check(AtLeast(0));
}

// The fish, their size and shape, smoothing, the frames and the depth prior.
void AddRunFlags(CLI::App* track, const std::shared_ptr<TrackArgs>& args) {
  track->add_option("--fish", args->options.shoal.num_fish, "Fish to track, ids 0 … N-1")
      ->capture_default_str()
      ->check(AtLeast(1));
  track->add_option("--estimate-size", args->options.fish_model.estimate_size, "Frames of the size pre-pass (0: off)")
      ->check(AtLeast(0));
  track
      ->add_option("--estimate-shape", args->options.fish_model.estimate_shape,
                   "Frames of the shape estimation, size included: the fish's own body height and width profiles "
                   "and fin sizes, each fish's written as fish_<id>.glb (0: off)")
      ->check(AtLeast(0));
  track
      ->add_option("--model-scale", args->options.fish_model.model_scale,
                   "The fish's size as a factor of the model's (the size pre-pass's start)")
      ->capture_default_str()
      ->check(Above(0));
  track->add_flag_callback(
      "--smooth", [args] { args->options.tracking.smooth = true; },
      "Rauch-Tung-Striebel smoothing of the whole sequence (default: with one view only)");
  track->add_flag_callback(
      "--no-smooth", [args] { args->options.tracking.smooth = false; }, "No smoothing, also with one view");
  track
      ->add_option("--fps", args->options.inputs.frame_rate,
                   "Frames per second of the recording (default: the videos' own, else 57)")
      ->check(AtLeast(0));
  track->add_option("--frames", args->settings.frames, "A:B, frames A (inclusive) to B (exclusive)");
  track->add_option("--depth-prior", args->settings.depth_prior,
                    "A:B, the fish's root keeps to heights A to B (metres, world z; a swimming plane as a thin range)");
}

// How the model contour is compared with the observed one.
void AddComparatorFlags(CLI::App* track, const std::shared_ptr<TrackArgs>& args) {
  track
      ->add_option("--loss", args->settings.loss,
                   "Robust loss of the contour residuals: none, huber, cauchy, or auto (cauchy for --video and "
                   "--images, which fishmocap segments; none for --masks)")
      ->check(CLI::IsMember(LossWords()))
      ->capture_default_str();
  track
      ->add_option("--size-uncertainty", args->settings.size_uncertainty,
                   "Relative 1 sigma of each view's silhouette size that the sigmas allow for, or auto (0.05 for "
                   "--video and --images, which fishmocap segments; 0 for --masks)")
      ->capture_default_str();
  track->add_option("--loss-scale", args->options.fit.comparator.loss_scale_px, "Scale of the robust loss, pixels")
      ->capture_default_str()
      ->check(Above(0));
  track
      ->add_option("--symmetric", args->options.fit.comparator.symmetric_weight,
                   "Weight of the symmetric (model to observed) term; 0: off")
      ->capture_default_str()
      ->check(AtLeast(0));
  track
      ->add_option("--groups", args->options.fit.groups,
                   "Mesh groups of the model contour, NAME,NAME,... (default: the model's enabled groups)")
      ->delimiter(',');
  track
      ->add_option("--optional-groups", args->settings.optional_groups,
                   "Mesh groups compared on their own beside the outer contour of the others, for fins that some "
                   "views or frames do not show: fins (every group but the largest), none, or NAME,NAME,...")
      ->delimiter(',')
      ->capture_default_str();
}

// The initialisation database, and the threads.
void AddInitialisationFlags(CLI::App* track, const std::shared_ptr<TrackArgs>& args) {
  track
      ->add_option("--init-candidates", args->options.tracking.fish.init_candidates,
                   "Initialisation database orientations fitted per initialisation; 0: the yaw x pitch grid only")
      ->capture_default_str()
      ->check(AtLeast(0));
  track
      ->add_option("--init-step", args->settings.init_step_deg,
                   "Yaw and pitch step of the initialisation database, degrees")
      ->capture_default_str()
      ->check(Above(0));
  CLI::Option* init_cache = track->add_option(
      "--init-cache", args->options.tracking.fish.init_database_cache,
      "File that keeps the initialisation database between runs (rebuilt when it does not match; default: one in "
      "the per-user cache folder, named by what the database depends on)");
  track
      ->add_flag("--no-init-cache", args->settings.no_init_cache,
                 "Build the initialisation database in this run, keep no file")
      ->excludes(init_cache);
  track
      ->add_option(
          "--threads", args->options.tracking.fish.init_database.num_threads,
          "Threads that build the initialisation database, evaluate a fit's views in parallel, and step several "
          "fish at once")
      ->capture_default_str()
      ->check(AtLeast(1));
}

// The CAM=VALUE flags into args->options' views and offsets. Throws
// fishmocap::Error naming the flag.
void ResolveCameraFlags(TrackArgs* args) {
  for (const std::string& value : args->masks)
    args->options.inputs.masks.push_back(SplitCameraValue(value, "--masks", "CAM=VALUE"));
  for (const std::string& value : args->videos)
    args->options.inputs.videos.push_back(SplitCameraValue(value, "--video", "CAM=VALUE"));
  for (const std::string& value : args->images)
    args->options.inputs.images.push_back(SplitCameraValue(value, "--images", "CAM=VALUE"));
  for (const std::string& value : args->offsets) {
    const auto [camera, count] = SplitCameraValue(value, "--offset", "CAM=VALUE");
    try {
      size_t used = 0;
      args->options.inputs.offsets[camera] = std::stoi(count, &used);
      if (used != count.size()) throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      FISHMOCAP_THROW("--offset '" << value << "': expected CAM=N with an integer N");
    }
  }
}

// The run's last line: the frames by status, the rate, the output.
void LogTrackSummary(const TrackSummary& summary, const std::string& output) {
  LogInfo(
      "{} frames: {} ok, {} reinitialised, {} depth_uncertain, {} uncertain, {} lost, {} without silhouette, {} "
      "without input; {} mirror images rejected; {:.1f} frames/s end to end (fit alone {:.1f}); wrote {}",
      summary.num_frames, summary.FramesWith(TrackStatus::kOk), summary.FramesWith(TrackStatus::kReinitialised),
      summary.FramesWith(TrackStatus::kDepthUncertain), summary.FramesWith(TrackStatus::kUncertain),
      summary.FramesWith(TrackStatus::kLost), summary.FramesWith(TrackStatus::kNoSilhouette),
      summary.FramesWith(TrackStatus::kNoInput), summary.num_mirror_images,
      summary.num_frames / std::max(summary.total_seconds, 1e-9),
      summary.num_frames / std::max(summary.fit_seconds, 1e-9), output);
}

}  // namespace

void AddTrackCommand(CLI::App& app) {
  auto args = std::make_shared<TrackArgs>();
  CLI::App* track = app.add_subcommand("track", "Fit the fish model to every frame of videos, images or masks");
  AddInputFlags(track, args);
  AddSegmentationFlags(track, args);
  AddModelFitFlags(track, args);
  AddRunFlags(track, args);
  AddComparatorFlags(track, args);
  AddInitialisationFlags(track, args);
  track->add_option("-o,--output", args->output, "Output folder")->required();
  track->callback([args, &app] {
    ResolveCameraFlags(args.get());
    args->options.outputs.quiet = app.get_option("--quiet")->as<bool>();
    args->settings.Apply(&args->options);
    LogTrackSummary(RunTrack(args->options, args->output), args->output);
  });
}

}  // namespace fishmocap::cli
