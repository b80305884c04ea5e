// Calibration targets seen in images: ChArUco and checkerboard boards, ArUco
// markers, and the OpenCV solvers that use them (intrinsic calibration, PnP).
// OpenCV (with contrib aruco, 4.6 API) is wrapped here; callers see Eigen and
// project types. Pixels follow docs/conventions.md (centre of pixel (0,0) at
// u = v = 0); lengths are metres.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/camera/pinhole_camera.h"
#include "fishmocap/geometry/rigid3.h"
#include "fishmocap/imaging/image_io.h"

namespace fishmocap {

enum class BoardType { kCharuco, kCheckerboard };

// A planar calibration board. Board frame: origin at the outer top-left
// corner of the printed squares, x along the squares_x direction (right on the
// print), y down the print, z = 0 on the board (z points into the board, away
// from a viewer of the printed side).
struct BoardSpec {
  BoardType type = BoardType::kCharuco;
  int squares_x = 9;            // squares along x (>= 3)
  int squares_y = 6;            // squares along y (>= 3)
  double square_size = 0.03;    // metres (> 0)
  double marker_size = 0.022;   // metres, ChArUco only (0 < marker_size < square_size)
  std::string dictionary = "DICT_5X5_100";  // ArUco dictionary of a ChArUco board

  // Throws fishmocap::Error naming the invalid field.
  void Check() const;
  // The inner corners in the board frame (metres), indexed by corner id:
  // id = row * (squares_x - 1) + column.
  std::vector<Eigen::Vector3d> CornerPoints() const;
  // "charuco:9x6:0.030:0.022:DICT_5X5_100" or "checkerboard:9x6:0.030".
  std::string ToString() const;
};

// Parses the ToString() form; throws fishmocap::Error saying what is wrong.
BoardSpec ParseBoardSpec(const std::string& text);

// The printable board as a gray image, `pixels_per_square` pixels per square
// and no margin: pixel (i, j) covers board x in [i, i+1) · square_size /
// pixels_per_square (y likewise). Black is 0, white 255.
Image8 DrawBoard(const BoardSpec& spec, int pixels_per_square);

// The board corners found in one image.
struct BoardDetection {
  std::vector<int> corner_ids;          // into BoardSpec::CornerPoints()
  std::vector<Eigen::Vector2d> pixels;  // sub-pixel corner positions
  // Sharpness of the board region: mean gradient magnitude across the found
  // corners' neighbourhoods over the local contrast, in 1/pixels (about
  // 0.3-0.5 for a sharp print, lower when blurred). 0 when nothing was found.
  double sharpness = 0.0;
};

// Finds the board's corners in an image (gray or RGB). A ChArUco board may be
// partly visible; a checkerboard must be wholly visible. An empty detection
// when the board is not found.
BoardDetection DetectBoard(const Image8& image, const BoardSpec& spec);

// Options of CalibrateIntrinsics.
struct IntrinsicsOptions {
  // Rational distortion model (k1..k6, p1, p2) instead of the 5-coefficient one.
  bool rational_model = false;
  // After a first solve, corners farther than max(outlier_px, 4 × RMS) pixels
  // from their projection are dropped and the camera is solved again (> 0).
  double outlier_px = 0.5;
};

struct IntrinsicsEstimate {
  PinholeCamera camera;
  double rms_px = 0.0;                  // over all corners of all views
  std::vector<double> view_rms_px;      // per view, in input order
  std::vector<Rigid3d> cam_from_board;  // per view
  // Standard deviations of fx, fy, cx, cy (pixels) from OpenCV's estimate.
  std::array<double, 4> std_fx_fy_cx_cy{};
  int num_outliers = 0;  // corners dropped before the final solve
};

// Calibrates one camera from board detections (>= 3 views, each >= 6
// corners). Throws fishmocap::Error when OpenCV fails.
IntrinsicsEstimate CalibrateIntrinsics(const std::vector<BoardDetection>& views, const BoardSpec& spec, int width,
                                       int height, const IntrinsicsOptions& options);

// An ArUco marker found in an image: its four corners in the order printed
// (top-left, top-right, bottom-right, bottom-left of the marker's black square).
struct MarkerDetection {
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners;
};

// Names "DICT_4X4_50" … "DICT_7X7_1000", "DICT_ARUCO_ORIGINAL"; throws for others.
void CheckDictionaryName(const std::string& dictionary);

// Detects the markers of a dictionary in an image, corners refined to sub-pixel.
std::vector<MarkerDetection> DetectMarkers(const Image8& image, const std::string& dictionary);

// The marker's image, gray, side_pixels square, including its one-bit black
// border (the black square spans the whole image).
Image8 DrawMarker(const std::string& dictionary, int id, int side_pixels);

// The pose of a camera from >= 4 3-D/2-D correspondences (world frame,
// metres; pixels of the distorted image): iterative PnP refined by
// Levenberg-Marquardt. nullopt when OpenCV finds no pose.
std::optional<Rigid3d> SolvePnP(const std::vector<Eigen::Vector3d>& points_in_world,
                                const std::vector<Eigen::Vector2d>& pixels, const PinholeCamera& camera);

}  // namespace fishmocap
