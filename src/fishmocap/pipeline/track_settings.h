// The options of `fishmocap track` that are given as words, as A:B ranges or
// in degrees, with the command line's defaults, and how they resolve into
// TrackOptions. The command line (cli/track_command.cc) and the Python module
// (python/) both take them from here, so the two agree on names, defaults and
// error messages.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "fishmocap/pipeline/track_run.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {

struct TrackSettings {
  std::string refraction = "exact";                     // exact, paper or none (--refraction)
  std::string method = "fast";                          // fast or paper (--method)
  std::string loss = "auto";                            // auto, none, huber or cauchy (--loss): AutomaticLoss for auto
  std::string size_uncertainty = "auto";                // a number >= 0 or auto (--size-uncertainty)
  std::string bend_params;                              // K, full, or empty: TrackOptions' default (--bend-params)
  std::string background = "median";                    // median, mog2 or knn (--background)
  std::string colour = "auto";                          // auto, colour or luma (--colour)
  std::vector<std::string> optional_groups = {"none"};  // fins, none, or group names (--optional-groups)
  std::string frames;       // A:B, frames A (inclusive) to B (exclusive); empty: all (--frames)
  std::string depth_prior;  // A:B, heights of the root in metres; empty: none (--depth-prior)
  double init_step_deg = InitialisationDatabaseOptions().yaw_step_deg;  // --init-step, degrees
  double bend_prior_deg = Degrees(FitOptions().bend_prior_turn);        // --bend-prior, degrees
  double pitch_prior_deg = Degrees(FitOptions().pitch_prior);           // --pitch-prior, degrees
  bool no_init_cache = false;                                           // --no-init-cache: no default cache file

  // Writes these settings into *options, whose views (masks, videos, images)
  // must already be set: the automatic loss and size uncertainty depend on
  // them, and so does the default initialisation cache (used unless
  // no_init_cache or options->tracking.fish.init_database_cache is set). Also sets
  // fit.num_threads to tracking.fish.init_database.num_threads. Throws
  // fishmocap::Error with a one-line message naming the flag, e.g.
  // "--frames 'x': expected A:B".
  void Apply(TrackOptions* options) const;
};

}  // namespace fishmocap
