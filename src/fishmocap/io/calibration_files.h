// The calibration files (docs/file-formats.md, "Calibration files") and the
// records they hold: the intrinsics of one camera (fishmocap-intrinsics/1),
// the marker layout (fishmocap-markers/1), the clicked points of a camera,
// the tank calibration report (fishmocap-calibration/1) and the refinement
// report (fishmocap-refinement/1). The runs that fill the records are
// pipeline/intrinsics_calibration.h, pipeline/tank_calibration.h and
// pipeline/calibration_refinement.h. Lengths are metres and angles radians in
// the records; the reports give rotations in degrees. Every reader throws
// fishmocap::Error naming the file and the field on a problem.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/camera/pinhole_camera.h"
#include "fishmocap/fit/scene_refinement.h"
#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/imaging/marker_layout.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// ---------------------------------------------------------------- intrinsics

// One board image's verdict in an intrinsics calibration.
struct IntrinsicsViewReport {
  std::string image;        // file name
  int num_corners = 0;
  double sharpness = 0.0;
  std::string rejection;    // empty when the view was used
  double rms_px = 0.0;      // reprojection RMS of a used view
};

// One camera's intrinsic calibration (CalibrateIntrinsicsFromImages).
struct IntrinsicsCalibration {
  IntrinsicsEstimate estimate;
  std::vector<IntrinsicsViewReport> views;  // in input order
  // Image regions (of a 3×3 grid: "top-left" … "bottom-right") where no used
  // view has a board corner.
  std::vector<std::string> uncovered_regions;
};

// fishmocap-intrinsics/1: {"format", "width", "height", "K", "distortion"
// (5 coefficients, or 8 when k4-k6 are not all 0), "rms_px",
// "outlier_corners", "std_fx_fy_cx_cy_px", "board", "views": [{"image",
// "corners", "sharpness", "rms_px" | "rejected"}], "uncovered_regions"}.
// Throws fishmocap::Error naming the file when it cannot be written.
void WriteIntrinsics(const IntrinsicsCalibration& calibration, const BoardSpec& board,
                     const std::filesystem::path& path);
// The camera of an intrinsics file (format, width, height, K, distortion).
PinholeCamera ReadIntrinsics(const std::filesystem::path& path);

// ------------------------------------------------------------------ markers

// fishmocap-markers/1: {"format", "dictionary", "marker_size",
// "markers": [{"id", "corners": [[x,y,z] × 4]}]}.
std::string MarkerLayoutToJson(const MarkerLayout& layout);
// Also throws for an unknown dictionary, a marker_size that is not > 0, no
// markers, or an id that appears twice.
MarkerLayout ReadMarkerLayout(const std::filesystem::path& path);

// ----------------------------------------------------------- clicked points

// A point of the tank clicked in a camera's image.
struct ClickedPoint {
  Eigen::Vector3d world = Eigen::Vector3d::Zero();  // world frame, metres
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // in the distorted image
};

// {"points": [{"world": [x,y,z], "pixel": [u,v]}]}, in file order (possibly
// empty).
std::vector<ClickedPoint> ReadClickedPoints(const std::filesystem::path& path);

// ---------------------------------------------------------- tank calibration

// A residual of one observed marker corner after refinement.
struct CornerResidual {
  int marker = 0;      // marker id (-1 for a clicked point)
  int corner = 0;      // 0-3, or the clicked point's index
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();  // projected - observed
};

// The cameras' poses relative to the tank (CalibrateTank).
struct TankCalibration {
  Scene scene;
  SceneRefinementResult refinement;
  std::vector<MarkerCornerObservation> observations;
  std::vector<std::vector<CornerResidual>> residuals;  // per camera
  std::vector<std::string> sources;                    // per camera: the image or points file
  std::optional<double> detected_water_level;          // metres, when detected
};

// fishmocap-calibration/1: per camera the RMS, the corner residuals and the
// pose uncertainties; the tank values and the marker observations (read back
// by ReadMarkerObservations).
std::string TankCalibrationReportJson(const TankCalibration& calibration);

// The marker observations stored in a calibration report, their cameras
// found by name in `scene`.
std::vector<MarkerCornerObservation> ReadMarkerObservations(const std::filesystem::path& report, const Scene& scene);

// ---------------------------------------------------------------- refinement

// The scene refined from boards under water (RefineCalibrationFromImages).
struct RefineCalibration {
  Scene initial;
  Scene refined;
  SceneRefinementResult refinement;
  int num_board_views = 0;
  int num_board_corners = 0;
  // Per kind of board view, [0] seen by two or more cameras, [1] by one: the
  // views, their corners and the corners' reprojection RMS in the refined
  // scene (pixels; 0 without corners).
  std::array<int, 2> board_views_of_kind = {0, 0};
  std::array<int, 2> board_corners_of_kind = {0, 0};
  std::array<double, 2> board_rms_px_of_kind = {0.0, 0.0};
  // Human lines: what changed and by how much.
  std::vector<std::string> changes;
};

// fishmocap-refinement/1: the board views of each kind, the solver's report,
// the changes, the tank values before and after with their σ, and per camera
// the RMS, the centre and the pose uncertainties.
std::string RefineReportJson(const RefineCalibration& calibration);

}  // namespace fishmocap
