// Test support: the observed contours of a posed fish in every camera of a
// scene, from binary masks ray-traced by synth (an independent renderer of
// the forward model that the fit uses).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fishmocap/fit/contour_residual.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// Per camera of scene.cameras: the crack points of all blobs of the fish's
// mask (observed_contour.h), pixels. The enabled groups of `model` (rig's
// model, or a copy of it with other groups enabled) give the triangles.
std::vector<std::vector<Eigen::Vector2d>> RayTracedContours(const Scene& scene, const FishModel& model,
                                                            const FishRig& rig, const FishPose& pose);

// The views of a frame: camera c with observed[c] (cameras must outlive them).
std::vector<ViewObservation> MakeViews(const std::vector<RefractiveCamera>& cameras,
                                       const std::vector<std::vector<Eigen::Vector2d>>& observed);

}  // namespace fishmocap
