#include "fishmocap/track/track_status.h"

#include "fishmocap/util/check.h"

namespace fishmocap {

std::string_view TrackStatusName(TrackStatus status) {
  switch (status) {
    case TrackStatus::kOk:
      return "ok";
    case TrackStatus::kReinitialised:
      return "reinitialised";
    case TrackStatus::kDepthUncertain:
      return "depth_uncertain";
    case TrackStatus::kUncertain:
      return "uncertain";
    case TrackStatus::kAmbiguous:
      return "ambiguous";
    case TrackStatus::kLost:
      return "lost";
    case TrackStatus::kNoSilhouette:
      return "no_silhouette";
    case TrackStatus::kNoInput:
      return "no_input";
    case TrackStatus::kGroundTruth:
      return "gt";
  }
  FISHMOCAP_THROW("unknown track status " << static_cast<int>(status));
}

std::optional<TrackStatus> TrackStatusFromName(std::string_view name) {
  for (TrackStatus status : kTrackStatuses) {
    if (TrackStatusName(status) == name) return status;
  }
  return std::nullopt;
}

bool HasTrustedPose(TrackStatus status) {
  return status == TrackStatus::kOk || status == TrackStatus::kReinitialised ||
         status == TrackStatus::kDepthUncertain || status == TrackStatus::kGroundTruth;
}

bool HasDeterminedPose(TrackStatus status) { return HasTrustedPose(status) && status != TrackStatus::kDepthUncertain; }

bool IsFittedPose(TrackStatus status) {
  return (HasTrustedPose(status) && status != TrackStatus::kGroundTruth) || status == TrackStatus::kUncertain ||
         status == TrackStatus::kAmbiguous;
}

}  // namespace fishmocap
