// Calibration runs (docs/calibration.md): intrinsics from board images, camera
// poses relative to the tank from markers on its outer corners, refractive
// refinement from boards held under water, the visual check of a scene and
// the printable marker sheet. Files: docs/file-formats.md. Units: metres and
// radians in the API, degrees in reports.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/fit/scene_refinement.h"
#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// ---------------------------------------------------------------- intrinsics

struct IntrinsicsCalibrationOptions {
  BoardSpec board;
  IntrinsicsOptions solver;
  // A view is rejected with fewer board corners than this (>= 6).
  int min_corners = 12;
  // A view is rejected below this corner sharpness (BoardDetection::sharpness,
  // 1/pixels; a step blurred by a Gaussian of sigma s pixels has about
  // 0.4 / s). >= 0.
  double min_sharpness = 0.15;
  // Fewer accepted views than this is an error (>= 3).
  int min_views = 5;
  // A higher overall reprojection RMS (pixels) is an error: the board
  // description does not match the board (> 0).
  double max_rms_px = 1.0;
  // No progress display on stderr.
  bool quiet = false;
  // Throws fishmocap::Error naming the first invalid field.
  void Check() const;
};

struct IntrinsicsViewReport {
  std::string image;        // file name
  int num_corners = 0;
  double sharpness = 0.0;
  std::string rejection;    // empty when the view was used
  double rms_px = 0.0;      // reprojection RMS of a used view
};

struct IntrinsicsCalibration {
  IntrinsicsEstimate estimate;
  std::vector<IntrinsicsViewReport> views;  // in input order
  // Image regions (of a 3×3 grid: "top-left" … "bottom-right") where no used
  // view has a board corner.
  std::vector<std::string> uncovered_regions;
};

// Calibrates one camera from board images (read as gray). Throws
// fishmocap::Error naming the folder and every rejected image when fewer than
// min_views images are usable, naming an image of another size than the
// first, or when the RMS exceeds max_rms_px.
IntrinsicsCalibration CalibrateIntrinsicsFromImages(const std::vector<std::filesystem::path>& images,
                                                    const IntrinsicsCalibrationOptions& options);

// fishmocap-intrinsics/1: {"format", "width", "height", "K", "distortion",
// "rms_px", "board", "views": [{"image", "corners", "sharpness", "rms_px" |
// "rejected"}], "uncovered_regions"}.
void WriteIntrinsics(const IntrinsicsCalibration& calibration, const BoardSpec& board,
                     const std::filesystem::path& path);
// Throws fishmocap::Error naming the file and field on a problem.
PinholeCamera ReadIntrinsics(const std::filesystem::path& path);

// ------------------------------------------------------------------ markers

// An ArUco marker stuck on the tank, its corners in the world frame in the
// order printed (top-left, top-right, bottom-right, bottom-left).
struct TankMarker {
  int id = 0;
  std::array<Eigen::Vector3d, 4> corners;
};

struct MarkerLayout {
  std::string dictionary = "DICT_4X4_50";
  double marker_size = 0.02;  // metres, side of the black square
  std::vector<TankMarker> markers;
  // The marker with this id, or nullptr.
  const TankMarker* Find(int id) const;
};

// The default layout for a tank, from its inner size and glass thickness:
// ids 0-3 at the corners of the front pane's outer face, 4-7 at the back
// pane's, 8-11 at the left wall's, 12-15 at the right wall's (each 3 mm in
// from the pane's outer edges, facing out), and 16-19 on horizontal tabs at
// the top of the tank (z = H) just left and right of the four vertical
// corners, 3 mm out, facing up.
MarkerLayout DefaultMarkerLayout(const Tank& tank, double marker_size);

// fishmocap-markers/1: {"format", "dictionary", "marker_size",
// "markers": [{"id", "corners": [[x,y,z] × 4]}]}.
std::string MarkerLayoutToJson(const MarkerLayout& layout);
MarkerLayout ReadMarkerLayout(const std::filesystem::path& path);

// A printable sheet of the layout's markers at true size with their ids
// (gray, `dpi` pixels per inch, A4 pages side by side when they do not fit one).
Image8 DrawMarkerSheet(const MarkerLayout& layout, int dpi);

// ---------------------------------------------------------------- tank poses

// One camera's input to the tank calibration: its intrinsics and either an
// image of the corner markers or a JSON file of clicked points
// ({"points": [{"world": [x,y,z], "pixel": [u,v]}]}).
struct TankCameraInput {
  std::string name;
  PinholeCamera intrinsics;
  std::filesystem::path marker_image;   // empty when points_file is given
  std::filesystem::path points_file;    // empty when marker_image is given
  std::optional<ViewThrough> view_through;  // nullopt: chosen from the geometry
};

struct TankCalibrationOptions {
  // A camera must see at least this many markers of the layout (>= 1); two
  // markers (8 corners) fix a pose, more make it more accurate.
  int min_markers = 2;
  // Marker positions are known in the tank frame, so each camera's pose is
  // fixed by its own markers and cameras need share none (a front and a top
  // camera see different faces). When true, every camera must share a marker
  // (or a clicked world point) with another, linking all of them, so that
  // their relative poses do not rest on the marker placement alone;
  // otherwise CalibrateTank throws. When false the groups are only logged.
  bool require_common_markers = false;
  // Detect the water level from the line where the surface meets the front
  // window in the image of the camera that looks through the front window
  // (otherwise the tank's water_level is kept).
  bool detect_water_level = false;
  SceneRefinementOptions refinement;
  void Check() const;
};

// A residual of one observed marker corner after refinement.
struct CornerResidual {
  int marker = 0;      // marker id (-1 for a clicked point)
  int corner = 0;      // 0-3, or the clicked point's index
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();  // projected - observed
};

struct TankCalibration {
  Scene scene;
  SceneRefinementResult refinement;
  std::vector<MarkerCornerObservation> observations;
  std::vector<std::vector<CornerResidual>> residuals;  // per camera
  std::vector<std::string> sources;                    // per camera: the image or points file
  std::optional<double> detected_water_level;          // metres, when detected
};

// Solves every camera's pose by PnP from its marker corners (outside the
// glass, so seen without refraction), then refines all cameras together.
// Throws fishmocap::Error naming the camera and its image or file on: an
// unreadable input, too few markers, a degenerate layout of the seen points,
// cameras that see no common markers (when require_common_markers), a PnP
// failure, or a camera that ends up not outside the tank.
TankCalibration CalibrateTank(const Tank& tank, const MarkerLayout& layout, const std::vector<TankCameraInput>& cameras,
                              const TankCalibrationOptions& options);

// The water level (metres) from the front window image of `camera` (which must
// look through the front window): the row of the strongest horizontal edge
// next to the predicted water line in columns across the window, converted to
// a height by the exact refractive projection. Throws when no line is found.
double DetectWaterLevel(const Scene& scene, int camera, const Image8& image, const std::string& source);

// fishmocap-calibration/1: per camera the RMS, the corner residuals and the
// pose uncertainties; the tank values and the marker observations (read back
// by RefineCalibration).
std::string TankCalibrationReportJson(const TankCalibration& calibration);

// ---------------------------------------------------------------- refinement

struct RefineCalibrationOptions {
  BoardSpec board;
  SceneRefinementOptions refinement;  // which tank values are refined
  int min_corners = 8;                // per image, to use it
  void Check() const;
};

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

// Refines the scene from board images under water. `image_dirs` pairs camera
// names with folders; images with the same file name in different folders
// show the same board pose; a pose seen by one camera only (a file name in one
// folder) is used too. `markers` are the marker observations of the tank
// calibration (they hold the cameras to the tank). Throws fishmocap::Error
// naming the folder or image when a folder is missing, an image is
// unreadable, or no board view is usable, and naming the cameras and their
// disagreement in pixels when the views cannot describe one scene.
RefineCalibration RefineCalibrationFromImages(const Scene& scene, const std::vector<MarkerCornerObservation>& markers,
                                              const std::vector<std::pair<std::string, std::filesystem::path>>& image_dirs,
                                              const RefineCalibrationOptions& options);

// The marker observations stored in a calibration report.
std::vector<MarkerCornerObservation> ReadMarkerObservations(const std::filesystem::path& report, const Scene& scene);

std::string RefineReportJson(const RefineCalibration& calibration);

// ------------------------------------------------------------------- check

// The camera image (gray or RGB) with the scene drawn over it, refracted: the
// edges of the water volume (yellow), the water line (cyan) and a 1 cm grid on
// the inner back wall (magenta). Throws when the image size differs from the
// camera's.
Image8 DrawSceneCheck(const Scene& scene, int camera, const Image8& image);

}  // namespace fishmocap
