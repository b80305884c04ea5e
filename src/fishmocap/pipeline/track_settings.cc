#include "fishmocap/pipeline/track_settings.h"

#include <cmath>
#include <stdexcept>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

void TrackSettings::Apply(TrackOptions* options) const {
  if (bend_params == "full") {
    options->fish_model.bend_params = kFullChainBends;
  } else if (!bend_params.empty()) {
    try {
      size_t used = 0;
      options->fish_model.bend_params = std::stoi(bend_params, &used);
      if (used != bend_params.size()) throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      FISHMOCAP_THROW("--bend-params '" << bend_params << "': expected a whole number or full");
    }
    FISHMOCAP_CHECK(options->fish_model.bend_params >= 0) << "--bend-params must be >= 0 or full";
  }
  options->segmentation.segmenter.method = ParseBackgroundMethod(background);
  options->segmentation.segmenter.colour = ParseColourUse(colour);
  if (!frames.empty()) {
    const size_t colon = frames.find(':');
    try {
      if (colon == std::string::npos) throw std::invalid_argument("no colon");
      options->inputs.first_frame = colon == 0 ? 0 : std::stoi(frames.substr(0, colon));
      options->inputs.last_frame = colon + 1 == frames.size() ? -1 : std::stoi(frames.substr(colon + 1));
    } catch (const std::exception&) {
      FISHMOCAP_THROW("--frames '" << frames << "': expected A:B");
    }
  }
  if (!depth_prior.empty()) {
    const size_t colon = depth_prior.find(':');
    try {
      if (colon == std::string::npos) throw std::invalid_argument("no colon");
      size_t used_low = 0, used_high = 0;
      const std::string low = depth_prior.substr(0, colon), high = depth_prior.substr(colon + 1);
      options->fit.depth_prior_low = std::stod(low, &used_low);
      options->fit.depth_prior_high = std::stod(high, &used_high);
      if (used_low != low.size() || used_high != high.size()) throw std::invalid_argument("trailing text");
    } catch (const std::exception&) {
      FISHMOCAP_THROW("--depth-prior '" << depth_prior << "': expected A:B, heights in metres");
    }
  }
  options->fit.refraction = ParseRefractionMethod(refraction);
  options->fit.method = ParseFitMethod(method);
  options->fit.bend_prior_turn = Radians(bend_prior_deg);
  options->fit.pitch_prior = Radians(pitch_prior_deg);
  if (loss == "auto") {
    options->fit.comparator.loss = AutomaticLoss(*options);
  } else if (const std::optional<RobustLoss> named = FindRobustLoss(loss)) {
    options->fit.comparator.loss = *named;
  } else {
    FISHMOCAP_THROW("--loss '" << loss << "': expected auto, none, huber or cauchy");
  }
  if (size_uncertainty == "auto") {
    options->fit.size_uncertainty = AutomaticSizeUncertainty(*options);
  } else {
    try {
      size_t used = 0;
      options->fit.size_uncertainty = std::stod(size_uncertainty, &used);
      if (used != size_uncertainty.size()) throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      FISHMOCAP_THROW("--size-uncertainty '" << size_uncertainty << "': expected a number >= 0 or auto");
    }
  }
  options->fish_model.fins_optional = optional_groups == std::vector<std::string>{"fins"};
  if (!options->fish_model.fins_optional && optional_groups != std::vector<std::string>{"none"}) {
    options->fit.optional_groups = optional_groups;
  }
  options->tracking.fish.init_database.yaw_step_deg = options->tracking.fish.init_database.pitch_step_deg =
      init_step_deg;
  options->fit.num_threads = options->tracking.fish.init_database.num_threads;
  if (!no_init_cache && options->tracking.fish.init_database_cache.empty()) {
    options->tracking.fish.init_database_cache = DefaultInitialisationCache(*options);
  }
}

}  // namespace fishmocap
