#include "fishmocap/track/track_lifecycle.h"

#include "fishmocap/util/check.h"

namespace fishmocap {

void TrackLifecycleOptions::Check() const {
  FISHMOCAP_CHECK(confirm_frames >= 1) << "confirm_frames must be >= 1";
  FISHMOCAP_CHECK(max_coast_frames >= 1) << "max_coast_frames must be >= 1";
}

TrackLifecycle::TrackLifecycle(const TrackLifecycleOptions& options) : options_(options) { options_.Check(); }

void TrackLifecycle::Enter(TrackPhase phase) {
  frames_in_phase_ = phase == phase_ ? frames_in_phase_ + 1 : 1;
  phase_ = phase;
}

void TrackLifecycle::Start() {
  FISHMOCAP_CHECK(phase_ == TrackPhase::kEnded) << "a track starts only on an id without one";
  Enter(options_.confirm_frames == 1 ? TrackPhase::kConfirmed : TrackPhase::kTentative);
}

void TrackLifecycle::Step(TrackStatus status) {
  FISHMOCAP_CHECK(has_track()) << "a frame of a track that has ended";
  const bool held = IsFittedPose(status);
  switch (phase_) {
    case TrackPhase::kTentative:
      if (!held) {
        End();
      } else if (frames_in_phase_ + 1 >= options_.confirm_frames) {
        Enter(TrackPhase::kConfirmed);
      } else {
        Enter(TrackPhase::kTentative);
      }
      return;
    case TrackPhase::kConfirmed:
    case TrackPhase::kCoasting:
      if (held) {
        Enter(TrackPhase::kConfirmed);
      } else if (phase_ == TrackPhase::kCoasting && frames_in_phase_ >= options_.max_coast_frames) {
        End();
      } else {
        Enter(TrackPhase::kCoasting);
      }
      return;
    case TrackPhase::kEnded:
      return;
  }
}

void TrackLifecycle::End() {
  phase_ = TrackPhase::kEnded;
  frames_in_phase_ = 0;
}

}  // namespace fishmocap
