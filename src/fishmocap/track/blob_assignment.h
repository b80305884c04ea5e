// Which blob each tracked fish follows in a frame: a global, gated
// assignment of the tracks' predictions to the blobs of each view
// (DESIGN.md step 8; the multi-object tracker's assignment rule).
//
// In each view separately, among the blobs that the association takes for
// fish (BlobRole::kFish):
// 1. A track and a blob may pair when the blob's contour centroid lies within
//    the track's gate of the track's predicted pixel: the fish's length in
//    pixels there plus `gate_sigmas` times the prediction's largest 1σ in
//    the image (its position covariance through the projection's Jacobian).
//    The cost of a pair is that distance (pixels).
// 2. The tracks get blobs one to one, the most pairs with the least total
//    cost (OptimalAssignment). So a track never takes a neighbour's blob that
//    another track explains better, and no two tracks sit on one fish while a
//    fish near both has no track.
// 3. A track left without a blob follows the nearest assigned blob whose
//    bounding box holds its predicted pixel, if one does: fish merged into
//    one silhouette, fitted jointly.
// A track follows nothing in a view where no blob is within its gate and no
// assigned blob's box holds its pixel: it coasts there, and it does not jump
// to a blob outside its gate.
//
// Identity confidence, per track and view where it got a blob of its own in
// step 2: 1 − d1 / d2, with d1 the pair's distance and d2 the nearest
// competing one (another fish blob from the track's predicted pixel, or
// another track's predicted pixel from the blob's centroid); 1 when no
// competitor lies within twice the gate. 0 for both tracks of a blob shared in step 3 (the
// silhouettes do not tell those fish apart: their motion does). A track's
// confidence is the least over its views; NaN where it follows no blob.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "fishmocap/imaging/blob_association.h"

namespace fishmocap {

// A track's prediction for the frame.
struct TrackPrediction {
  Eigen::Vector3d root = Eigen::Vector3d::Zero();        // world, metres (inside the water)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of the root, world axes, m²
};

struct BlobAssignmentOptions {
  double fish_length = 0.05;  // metres (> 0)
  double gate_sigmas = 3.0;   // >= 0
  void Check() const;         // throws fishmocap::Error naming the field
};

struct TrackBlobs {
  // The blob (index into the view's blobs, or -1) of every view that each
  // track follows: blob_of_view[track][view].
  std::vector<std::vector<int>> blob_of_view;
  std::vector<double> identity_confidence;  // per track, [0, 1]; NaN: no blob
};

// `predictions[t]`: nullopt for a track that has none yet (it follows
// nothing here). `association.role` gives the fish blobs; `views` the
// cameras and blobs (a view with a null camera or no blobs gives -1).
TrackBlobs AssignTracksToBlobs(const BlobAssociation& association, const std::vector<BlobView>& views,
                               const std::vector<std::optional<TrackPrediction>>& predictions,
                               const BlobAssignmentOptions& options);

}  // namespace fishmocap
