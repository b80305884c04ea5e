// Synthetic swimming: smooth 3-D paths inside the water with deliberate close
// passes along the windows, a carangiform travelling wave along the spine and
// tail, turning bends, burst-and-glide phases, and several fish that follow,
// cross, school, or meet and turn back.
//
// Ground truth is generated on the model's full joint chain (one lateral bend
// value per bendable chain joint, FishRig with num_bend = chain size − 1), so
// a fitter with fewer bend parameters meets real model mismatch.
#pragma once

#include <vector>

#include "fishmocap/model/fish_rig.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// How several fish move relative to the first one.
enum class Interaction {
  kIndependent,  // each fish has its own path; the paths cross each other
  kFollowing,    // each fish follows the one before, delayed, with a slowly turning offset
  kSchooling,    // all follow fish 0 side by side, with small offsets
  // Fish 2p and 2p + 1 swim at each other along one path, meet head to head
  // (one silhouette), turn round there and swim back apart, again and again.
  kMeeting,
};

struct SwimOptions {
  double frame_rate = 57.0;          // frames per second
  double cruise_speed = 0.035;       // mean swimming speed, m/s
  double tail_beat_min_hz = 3.0;     // tail-beat frequency in glides and slow swimming
  double tail_beat_max_hz = 6.0;     // during bursts
  double tail_amplitude = 0.35;      // lateral bend of the last chain joint at full beat, radians
  double burst_fraction = 0.3;       // fraction of the time spent in bursts
  // The body surface passes within [close_pass_min, close_pass_max] metres of
  // the front window and of the right window once per lap.
  double close_pass_min = 0.003;
  double close_pass_max = 0.005;
  double wall_margin = 0.008;        // otherwise the body stays this far from every face, metres
  double max_pitch = 0.45;           // radians
  Interaction interaction = Interaction::kFollowing;
  // Each fish's own size, a factor of `scale` (GenerateSwimming) per fish, > 0;
  // empty = 1 for every fish. The margins to the faces hold for that size.
  std::vector<double> fish_sizes;
  unsigned seed = 1;
  void Check() const;
};

// The motion of one fish: one pose per frame (bend has one value per bendable
// chain joint), and the tail-beat frequency used at each frame (Hz).
struct FishMotion {
  std::vector<FishPose> poses;
  std::vector<double> tail_beat_hz;
};

// Generates num_fish motions of num_frames frames for fish rigged by `rig`
// (num_bend must equal chain().size() − 1), scaled by `scale` (length, width,
// height), swimming in `tank`. Deterministic for a given seed. Throws
// fishmocap::Error when the fish cannot fit in the water with the margins.
std::vector<FishMotion> GenerateSwimming(const FishRig& rig, const Eigen::Vector3d& scale, const Tank& tank,
                                         int num_fish, int num_frames, const SwimOptions& options);

}  // namespace fishmocap
