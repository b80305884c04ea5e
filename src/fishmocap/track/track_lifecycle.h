// The lifecycle of one fish id's track, frame by frame:
//
//   ended ──start──▶ tentative ──confirm_frames held in a row──▶ confirmed
//     ▲                  │ not held                               │ ▲
//     │◀─────────────────┘                               not held │ │ held
//     │                                                           ▼ │
//     └────── max_coast_frames, a duplicate, re-acquisition ── coasting
//
// - An id starts (ended → tentative) with a trusted initialisation.
// - A frame holds the track when its fit matches the fish's silhouette
//   (IsFittedPose: ok, reinitialised, depth_uncertain or uncertain); lost,
//   no_silhouette and no_input do not.
// - tentative → confirmed after confirm_frames frames in a row that hold it
//   (the start included); a tentative track that is not held ends: it was
//   started on something that is not a fish it can follow.
// - confirmed → coasting on a frame that does not hold it, and back on one
//   that does. A coasting track predicts by its motion model only.
// - coasting → ended on a frame that does not hold it after max_coast_frames
//   coasting frames in a row: the prediction no longer says where its fish is.
// - Any track ends when the shoal tracker drops it as another's duplicate,
//   or lets the id re-acquire its fish elsewhere (shoal_tracker.h).
// An ended id has no track: it starts again on a fish that no track explains.
#pragma once

#include "fishmocap/track/track_status.h"

namespace fishmocap {

enum class TrackPhase { kEnded, kTentative, kConfirmed, kCoasting };

struct TrackLifecycleOptions {
  int confirm_frames = 3;     // >= 1
  int max_coast_frames = 30;  // >= 1
  void Check() const;         // throws fishmocap::Error naming the field
};

class TrackLifecycle {
 public:
  explicit TrackLifecycle(const TrackLifecycleOptions& options);

  TrackPhase phase() const { return phase_; }
  bool has_track() const { return phase_ != TrackPhase::kEnded; }
  // Frames in a row in the current phase (1 on entering it).
  int frames_in_phase() const { return frames_in_phase_; }

  // The id's track started this frame (from ended): tentative, or confirmed
  // when confirm_frames is 1.
  void Start();
  // A frame of a track that exists, with that frame's status.
  void Step(TrackStatus status);
  // The track ends (a duplicate, or a re-acquisition).
  void End();

 private:
  void Enter(TrackPhase phase);

  TrackLifecycleOptions options_;
  TrackPhase phase_ = TrackPhase::kEnded;
  int frames_in_phase_ = 0;
};

}  // namespace fishmocap
