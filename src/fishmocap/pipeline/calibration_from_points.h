// `fishmocap calibrate from-points`: one camera, with no board and no
// intrinsics, from the tank's corners picked in one of its images
// (scene/tank_points.h, `fishmocap scene pick`; docs/calibration.md, "One
// camera above the tank, no board").
#pragma once

#include <string>

#include "fishmocap/fit/camera_from_points.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/scene/tank_points.h"

namespace fishmocap {

struct PickedCameraCalibration {
  Scene scene;                        // the tank and the one camera
  std::vector<TankPointPick> points;  // the picks used, in the order of estimate.residual_px
  CameraFromPointsResult estimate;
};

// The camera `camera_name` of `tank` from `picks` (read from `source`, which
// prefixes every error). The image size is the picks'. Throws fishmocap::Error.
PickedCameraCalibration CalibrateFromPickedPoints(const Tank& tank, const TankPointPicks& picks,
                                                  const std::string& source, const std::string& camera_name,
                                                  CameraFromPointsOptions options);

// The report (fishmocap-points-calibration/1, docs/file-formats.md): the
// camera's values with their 1σ, and every point's residual.
std::string PickedCalibrationReportJson(const PickedCameraCalibration& calibration);

// Human lines of the same: focal length, k1, camera centre and height above
// the floor with their 1σ, the RMS and the worst point, and the notes.
std::vector<std::string> DescribePickedCalibration(const PickedCameraCalibration& calibration);

}  // namespace fishmocap
