// The status of one fish in one frame: the params.csv `status` word
// (docs/file-formats.md), written by `track`, read by evaluate, the
// exporters, the viewer and the report. This is its one name table.
#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace fishmocap {

enum class TrackStatus {
  kOk,              // a trusted fit, its position fixed on every axis
  kReinitialised,   // a trusted fit after the prediction's fit failed
  kDepthUncertain,  // trusted but for the position along one line of sight (its σ says how far)
  kUncertain,       // fitted, but the views do not fix where the fish is: no trusted pose
  kAmbiguous,       // fitted, but its mirror about the view explains the silhouette about as well: no trusted pose
  kLost,            // no fit near the observed contour: the filter's prediction
  kNoSilhouette,    // no view shows the fish: the filter's prediction
  kNoInput,         // no view had a frame: the filter's prediction
  kGroundTruth,     // a synthetic dataset's true pose (gt/params.csv)
};

// Every status, in the order of the tables (summary.json, the report).
inline constexpr std::array<TrackStatus, 9> kTrackStatuses = {
    TrackStatus::kOk,           TrackStatus::kReinitialised, TrackStatus::kDepthUncertain,
    TrackStatus::kUncertain,    TrackStatus::kAmbiguous,     TrackStatus::kLost,
    TrackStatus::kNoSilhouette, TrackStatus::kNoInput,       TrackStatus::kGroundTruth};

// The params.csv word: "ok", "reinitialised", "depth_uncertain",
// "uncertain", "ambiguous", "lost", "no_silhouette", "no_input", "gt".
std::string_view TrackStatusName(TrackStatus status);
// The status of a params.csv word; nullopt for any other word.
std::optional<TrackStatus> TrackStatusFromName(std::string_view name);

// A trusted pose: ok, reinitialised, depth_uncertain and gt. The exporters,
// joints.csv and the error statistics use these rows only.
bool HasTrustedPose(TrackStatus status);
// A trusted pose whose position is fixed on every axis: HasTrustedPose but
// not depth_uncertain.
bool HasDeterminedPose(TrackStatus status);
// A pose fitted to this frame's silhouettes, trusted or not (HasTrustedPose,
// uncertain or ambiguous; not gt); the other rows are predictions.
bool IsFittedPose(TrackStatus status);

}  // namespace fishmocap
