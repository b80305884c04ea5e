#include "fishmocap/track/blob_assignment.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "fishmocap/util/assignment.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A track's predicted pixel in one view and its gate (pixels).
struct Gate {
  Eigen::Vector2d pixel;
  double radius_px;
};

std::optional<Gate> GateOf(const RefractiveCamera& camera, const TrackPrediction& prediction,
                           const BlobAssignmentOptions& options) {
  Eigen::Vector2d pixel;
  Eigen::Matrix<double, 2, 3> jacobian;
  if (camera.ProjectWithJacobian(prediction.root, RefractionMethod::kExact, &pixel, &jacobian) != Visibility::kOk) {
    return std::nullopt;
  }
  const Eigen::JacobiSVD<Eigen::Matrix<double, 2, 3>> svd(jacobian);
  const double length_px = options.fish_length * svd.singularValues()(0);
  const Eigen::Matrix2d image_covariance = jacobian * prediction.covariance * jacobian.transpose();
  const double sigma_px =
      std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(image_covariance).eigenvalues()(1)));
  return Gate{pixel, length_px + options.gate_sigmas * sigma_px};
}

}  // namespace

void BlobAssignmentOptions::Check() const {
  FISHMOCAP_CHECK(fish_length > 0) << "fish_length: must be > 0 metres";
  FISHMOCAP_CHECK(gate_sigmas >= 0) << "gate_sigmas: must be >= 0";
}

TrackBlobs AssignTracksToBlobs(const BlobAssociation& association, const std::vector<BlobView>& views,
                               const std::vector<std::optional<TrackPrediction>>& predictions,
                               const BlobAssignmentOptions& options) {
  options.Check();
  const int num_tracks = static_cast<int>(predictions.size()), num_views = static_cast<int>(views.size());
  TrackBlobs result;
  std::vector<std::vector<int>>& followed = result.blob_of_view;
  followed.assign(num_tracks, std::vector<int>(num_views, -1));
  result.identity_confidence.assign(num_tracks, std::numeric_limits<double>::quiet_NaN());
  auto lower_confidence = [&](int t, double confidence) {
    double& kept = result.identity_confidence[t];
    kept = std::isnan(kept) ? confidence : std::min(kept, confidence);
  };
  for (int v = 0; v < num_views; ++v) {
    if (!views[v].camera || !views[v].blobs) continue;
    const std::vector<ObservedBlob>& blobs = *views[v].blobs;
    std::vector<int> fish_blobs;
    for (int b = 0; b < static_cast<int>(blobs.size()); ++b) {
      if (v < static_cast<int>(association.role.size()) && b < static_cast<int>(association.role[v].size()) &&
          association.role[v][b] == BlobRole::kFish) {
        fish_blobs.push_back(b);
      }
    }
    std::vector<std::optional<Gate>> gates(num_tracks);
    for (int t = 0; t < num_tracks; ++t) {
      if (predictions[t]) gates[t] = GateOf(*views[v].camera, *predictions[t], options);
    }
    std::vector<Eigen::Vector2d> centroids;
    for (int b : fish_blobs) centroids.push_back(ContourCentroid(blobs[b]));
    std::vector<std::vector<double>> cost(
        num_tracks, std::vector<double>(fish_blobs.size(), std::numeric_limits<double>::infinity()));
    for (int t = 0; t < num_tracks; ++t) {
      if (!gates[t]) continue;
      for (size_t k = 0; k < fish_blobs.size(); ++k) {
        const double distance = (centroids[k] - gates[t]->pixel).norm();
        if (distance <= gates[t]->radius_px) cost[t][k] = distance;
      }
    }
    const std::vector<int> assigned = fish_blobs.empty() ? std::vector<int>(num_tracks, -1) : OptimalAssignment(cost);
    std::vector<bool> is_assigned(fish_blobs.size(), false);
    for (int t = 0; t < num_tracks; ++t) {
      if (assigned[t] < 0) continue;
      followed[t][v] = fish_blobs[assigned[t]];
      is_assigned[assigned[t]] = true;
      // The nearest competitor: another blob for this track, another track for this blob.
      const double mine = (centroids[assigned[t]] - gates[t]->pixel).norm();
      double competing = 2.0 * gates[t]->radius_px;
      for (size_t k = 0; k < fish_blobs.size(); ++k) {
        if (int(k) != assigned[t]) competing = std::min(competing, (centroids[k] - gates[t]->pixel).norm());
      }
      for (int u = 0; u < num_tracks; ++u) {
        if (u != t && gates[u]) competing = std::min(competing, (centroids[assigned[t]] - gates[u]->pixel).norm());
      }
      lower_confidence(t, competing > 0.0 ? std::clamp(1.0 - mine / competing, 0.0, 1.0) : 0.0);
    }
    for (int t = 0; t < num_tracks; ++t) {  // merged fish: an assigned blob whose box holds the pixel
      if (followed[t][v] >= 0 || !gates[t]) continue;
      double nearest = std::numeric_limits<double>::infinity();
      for (size_t k = 0; k < fish_blobs.size(); ++k) {
        const bool inside = PixelBox(blobs[fish_blobs[k]]).contains(gates[t]->pixel);
        const double distance = (centroids[k] - gates[t]->pixel).norm();
        if (is_assigned[k] && inside && distance < nearest) {
          nearest = distance;
          followed[t][v] = fish_blobs[k];
        }
      }
      if (followed[t][v] < 0) continue;
      lower_confidence(t, 0.0);
      for (int u = 0; u < num_tracks; ++u) {  // and the blob's owner
        if (assigned[u] >= 0 && fish_blobs[assigned[u]] == followed[t][v]) lower_confidence(u, 0.0);
      }
    }
  }
  return result;
}

}  // namespace fishmocap
