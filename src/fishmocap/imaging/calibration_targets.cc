#include "fishmocap/imaging/calibration_targets.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Half size (pixels) of the window of the final ChArUco corner refinement.
constexpr int kCharucoRefineHalfWindow = 3;

struct DictionaryName {
  const char* name;
  cv::aruco::PREDEFINED_DICTIONARY_NAME id;
};

constexpr DictionaryName kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50},     {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250},   {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50},     {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250},   {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50},     {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250},   {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50},     {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250},   {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
};

cv::Ptr<cv::aruco::Dictionary> GetDictionary(const std::string& name) {
  for (const DictionaryName& entry : kDictionaries) {
    if (name == entry.name) return cv::aruco::getPredefinedDictionary(entry.id);
  }
  std::string names;
  for (const DictionaryName& entry : kDictionaries) names += std::string(names.empty() ? "" : ", ") + entry.name;
  FISHMOCAP_THROW("unknown ArUco dictionary '" << name << "' (known: " << names << ")");
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const BoardSpec& spec) {
  return cv::aruco::CharucoBoard::create(spec.squares_x, spec.squares_y, static_cast<float>(spec.square_size),
                                         static_cast<float>(spec.marker_size), GetDictionary(spec.dictionary));
}

cv::Mat GrayView(const Image8& image, cv::Mat* storage) {
  FISHMOCAP_CHECK(image.channels == 1 || image.channels == 3) << "a gray or RGB image";
  cv::Mat wrapped(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
                  const_cast<uint8_t*>(image.data.data()));
  if (image.channels == 1) return wrapped;
  cv::cvtColor(wrapped, *storage, cv::COLOR_RGB2GRAY);
  return *storage;
}

Image8 ToImage(const cv::Mat& gray) {
  Image8 image(gray.cols, gray.rows, 1);
  for (int row = 0; row < gray.rows; ++row) std::copy_n(gray.ptr<uint8_t>(row), gray.cols, &image.At(0, row));
  return image;
}

// Mean over the corners of (largest gradient magnitude within 4 px) / (grey
// range within 10 px): the inverse edge width of a blurred step.
double CornerSharpness(const cv::Mat& gray, const std::vector<Eigen::Vector2d>& corners) {
  if (corners.empty()) return 0.0;
  cv::Mat gx, gy, magnitude;
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  cv::magnitude(gx, gy, magnitude);
  double sum = 0.0;
  int count = 0;
  for (const Eigen::Vector2d& corner : corners) {
    const int x = static_cast<int>(std::lround(corner.x()));
    const int y = static_cast<int>(std::lround(corner.y()));
    const cv::Rect inner = cv::Rect(x - 4, y - 4, 9, 9) & cv::Rect(0, 0, gray.cols, gray.rows);
    const cv::Rect outer = cv::Rect(x - 10, y - 10, 21, 21) & cv::Rect(0, 0, gray.cols, gray.rows);
    if (inner.area() == 0) continue;
    double max_gradient = 0.0, low = 0.0, high = 0.0;
    cv::minMaxLoc(magnitude(inner), nullptr, &max_gradient);
    cv::minMaxLoc(gray(outer), &low, &high);
    if (high - low < 10.0) continue;
    sum += max_gradient / (high - low);
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

std::vector<cv::Point3f> ObjectPoints(const BoardSpec& spec, const BoardDetection& view) {
  const std::vector<Eigen::Vector3d> corners = spec.CornerPoints();
  std::vector<cv::Point3f> points;
  for (int id : view.corner_ids) {
    FISHMOCAP_CHECK(id >= 0 && id < static_cast<int>(corners.size())) << "corner id " << id << " on the board";
    points.emplace_back(corners[id].x(), corners[id].y(), corners[id].z());
  }
  return points;
}

std::vector<cv::Point2f> ImagePoints(const std::vector<Eigen::Vector2d>& pixels) {
  std::vector<cv::Point2f> points;
  for (const Eigen::Vector2d& p : pixels) points.emplace_back(p.x(), p.y());
  return points;
}

cv::Matx33d CameraMatrix(const PinholeCamera& camera) {
  return cv::Matx33d(camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
}

Rigid3d RigidFromRodrigues(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  const double angle = cv::norm(rvec);
  const Eigen::Vector3d axis =
      angle > 0 ? Eigen::Vector3d(Eigen::Vector3d(rvec[0], rvec[1], rvec[2]) / angle) : Eigen::Vector3d::UnitX();
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)), Eigen::Vector3d(tvec[0], tvec[1], tvec[2]));
}

}  // namespace

void BoardSpec::Check() const {
  FISHMOCAP_CHECK(squares_x >= 3 && squares_y >= 3) << "board: squares must be at least 3x3, got " << squares_x
                                                    << "x" << squares_y;
  FISHMOCAP_CHECK(square_size > 0) << "board: square size must be positive, got " << square_size;
  if (type == BoardType::kCharuco) {
    FISHMOCAP_CHECK(marker_size > 0 && marker_size < square_size)
        << "board: marker size must lie in (0, square size), got " << marker_size;
    CheckDictionaryName(dictionary);
  }
}

std::vector<Eigen::Vector3d> BoardSpec::CornerPoints() const {
  std::vector<Eigen::Vector3d> points;
  for (int row = 1; row < squares_y; ++row) {
    for (int column = 1; column < squares_x; ++column) {
      points.emplace_back(column * square_size, row * square_size, 0.0);
    }
  }
  return points;
}

std::string BoardSpec::ToString() const {
  std::ostringstream text;
  text << (type == BoardType::kCharuco ? "charuco:" : "checkerboard:") << squares_x << "x" << squares_y << ":"
       << square_size;
  if (type == BoardType::kCharuco) text << ":" << marker_size << ":" << dictionary;
  return text.str();
}

BoardSpec ParseBoardSpec(const std::string& text) {
  std::vector<std::string> fields;
  std::stringstream stream(text);
  for (std::string field; std::getline(stream, field, ':');) fields.push_back(field);
  const char* kForm = " (expected charuco:SXxSY:SQUARE:MARKER:DICT or checkerboard:SXxSY:SQUARE, metres)";
  FISHMOCAP_CHECK(!fields.empty()) << "board '" << text << "': empty" << kForm;
  BoardSpec spec;
  if (fields[0] == "charuco") {
    spec.type = BoardType::kCharuco;
    FISHMOCAP_CHECK(fields.size() == 5) << "board '" << text << "': 5 fields needed" << kForm;
  } else if (fields[0] == "checkerboard") {
    spec.type = BoardType::kCheckerboard;
    FISHMOCAP_CHECK(fields.size() == 3) << "board '" << text << "': 3 fields needed" << kForm;
  } else {
    FISHMOCAP_THROW("board '" << text << "': unknown type '" << fields[0] << "'" << kForm);
  }
  char times = 0;
  std::istringstream squares(fields[1]);
  if (!(squares >> spec.squares_x >> times >> spec.squares_y) || times != 'x' || !squares.eof()) {
    FISHMOCAP_THROW("board '" << text << "': squares '" << fields[1] << "' is not SXxSY" << kForm);
  }
  try {
    spec.square_size = std::stod(fields[2]);
    if (spec.type == BoardType::kCharuco) {
      spec.marker_size = std::stod(fields[3]);
      spec.dictionary = fields[4];
    }
  } catch (const std::exception&) {
    FISHMOCAP_THROW("board '" << text << "': a size is not a number" << kForm);
  }
  spec.Check();
  return spec;
}

Image8 DrawBoard(const BoardSpec& spec, int pixels_per_square) {
  spec.Check();
  FISHMOCAP_CHECK(pixels_per_square >= 8) << "at least 8 pixels per square";
  const cv::Size size(spec.squares_x * pixels_per_square, spec.squares_y * pixels_per_square);
  cv::Mat gray;
  if (spec.type == BoardType::kCharuco) {
    MakeCharucoBoard(spec)->draw(size, gray, /*marginSize=*/0, /*borderBits=*/1);
  } else {
    gray = cv::Mat(size, CV_8UC1, cv::Scalar(255));
    for (int row = 0; row < spec.squares_y; ++row) {
      for (int column = 0; column < spec.squares_x; ++column) {
        if ((row + column) % 2 == 0) {
          gray(cv::Rect(column * pixels_per_square, row * pixels_per_square, pixels_per_square, pixels_per_square))
              .setTo(0);
        }
      }
    }
  }
  return ToImage(gray);
}

BoardDetection DetectBoard(const Image8& image, const BoardSpec& spec) {
  spec.Check();
  cv::Mat storage;
  const cv::Mat gray = GrayView(image, &storage);
  BoardDetection detection;
  if (spec.type == BoardType::kCharuco) {
    const cv::Ptr<cv::aruco::CharucoBoard> board = MakeCharucoBoard(spec);
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(gray, board->dictionary, marker_corners, marker_ids);
    if (marker_ids.empty()) return detection;
    std::vector<cv::Point2f> corners;
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, board, corners, ids);
    // interpolateCornersCharuco's refinement window can reach the markers'
    // edges, which biases corners by up to a few tenths of a pixel; refine
    // again in a window that stays within the two touching squares.
    if (!corners.empty()) {
      cv::cornerSubPix(gray, corners, cv::Size(kCharucoRefineHalfWindow, kCharucoRefineHalfWindow), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    }
    for (size_t i = 0; i < ids.size(); ++i) {
      detection.corner_ids.push_back(ids[i]);
      detection.pixels.emplace_back(corners[i].x, corners[i].y);
    }
  } else {
    const cv::Size pattern(spec.squares_x - 1, spec.squares_y - 1);
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(gray, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      return detection;
    }
    cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    for (size_t i = 0; i < corners.size(); ++i) {
      detection.corner_ids.push_back(static_cast<int>(i));
      detection.pixels.emplace_back(corners[i].x, corners[i].y);
    }
  }
  detection.sharpness = CornerSharpness(gray, detection.pixels);
  return detection;
}

IntrinsicsEstimate CalibrateIntrinsics(const std::vector<BoardDetection>& views, const BoardSpec& spec, int width,
                                       int height, const IntrinsicsOptions& options) {
  FISHMOCAP_CHECK(views.size() >= 3) << "intrinsic calibration needs at least 3 views, got " << views.size();
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const BoardDetection& view : views) {
    FISHMOCAP_CHECK(view.pixels.size() >= 6) << "a view with at least 6 corners";
    object_points.push_back(ObjectPoints(spec, view));
    image_points.push_back(ImagePoints(view.pixels));
  }
  cv::Mat camera_matrix, distortion, std_intrinsics, std_extrinsics, view_errors;
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = options.rational_model ? cv::CALIB_RATIONAL_MODEL : 0;
  IntrinsicsEstimate estimate;
  auto calibrate = [&] {
    try {
      estimate.rms_px = cv::calibrateCamera(object_points, image_points, cv::Size(width, height), camera_matrix,
                                            distortion, rvecs, tvecs, std_intrinsics, std_extrinsics, view_errors,
                                            flags);
    } catch (const cv::Exception& error) {
      FISHMOCAP_THROW("intrinsic calibration failed in OpenCV: " << error.msg);
    }
  };
  calibrate();
  // Drop outlying corners (a mis-refined corner), then solve again.
  const double limit = std::max(options.outlier_px, 4.0 * estimate.rms_px);
  int dropped = 0;
  for (size_t view = 0; view < object_points.size(); ++view) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object_points[view], rvecs[view], tvecs[view], camera_matrix, distortion, projected);
    std::vector<cv::Point3f> kept_object;
    std::vector<cv::Point2f> kept_image;
    for (size_t i = 0; i < projected.size(); ++i) {
      if (cv::norm(projected[i] - image_points[view][i]) > limit) {
        ++dropped;
        continue;
      }
      kept_object.push_back(object_points[view][i]);
      kept_image.push_back(image_points[view][i]);
    }
    object_points[view] = kept_object;
    image_points[view] = kept_image;
  }
  if (dropped > 0) calibrate();
  estimate.num_outliers = dropped;
  PinholeCamera::Distortion coefficients{};
  for (int i = 0; i < std::min<int>(8, static_cast<int>(distortion.total())); ++i) {
    coefficients[i] = distortion.at<double>(i);
  }
  estimate.camera = PinholeCamera(width, height, camera_matrix.at<double>(0, 0), camera_matrix.at<double>(1, 1),
                                  camera_matrix.at<double>(0, 2), camera_matrix.at<double>(1, 2), coefficients);
  for (int i = 0; i < 4; ++i) estimate.std_fx_fy_cx_cy[i] = std_intrinsics.at<double>(i);
  for (size_t i = 0; i < views.size(); ++i) {
    estimate.view_rms_px.push_back(view_errors.at<double>(static_cast<int>(i)));
    estimate.cam_from_board.push_back(RigidFromRodrigues(rvecs[i], tvecs[i]));
  }
  return estimate;
}

void CheckDictionaryName(const std::string& dictionary) { GetDictionary(dictionary); }

std::vector<MarkerDetection> DetectMarkers(const Image8& image, const std::string& dictionary) {
  cv::Mat storage;
  const cv::Mat gray = GrayView(image, &storage);
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(gray, GetDictionary(dictionary), corners, ids, parameters);
  std::vector<MarkerDetection> markers;
  for (size_t i = 0; i < ids.size(); ++i) {
    MarkerDetection marker;
    marker.id = ids[i];
    for (int k = 0; k < 4; ++k) marker.corners[k] = Eigen::Vector2d(corners[i][k].x, corners[i][k].y);
    markers.push_back(marker);
  }
  std::sort(markers.begin(), markers.end(), [](const MarkerDetection& a, const MarkerDetection& b) { return a.id < b.id; });
  return markers;
}

Image8 DrawMarker(const std::string& dictionary, int id, int side_pixels) {
  cv::Mat gray;
  try {
    cv::aruco::drawMarker(GetDictionary(dictionary), id, side_pixels, gray, /*borderBits=*/1);
  } catch (const cv::Exception& error) {
    FISHMOCAP_THROW("cannot draw marker " << id << " of " << dictionary << ": " << error.msg);
  }
  return ToImage(gray);
}

std::optional<Rigid3d> SolvePnP(const std::vector<Eigen::Vector3d>& points_in_world,
                                const std::vector<Eigen::Vector2d>& pixels, const PinholeCamera& camera) {
  FISHMOCAP_CHECK(points_in_world.size() == pixels.size() && pixels.size() >= 4)
      << "PnP needs >= 4 matching points, got " << points_in_world.size() << " and " << pixels.size();
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& p : points_in_world) object.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> image;
  for (const Eigen::Vector2d& p : pixels) image.emplace_back(p.x(), p.y());
  std::vector<double> distortion(camera.distortion().begin(), camera.distortion().end());
  cv::Vec3d rvec, tvec;
  try {
    if (!cv::solvePnP(object, image, CameraMatrix(camera), distortion, rvec, tvec, false, cv::SOLVEPNP_SQPNP)) {
      return std::nullopt;
    }
    cv::solvePnPRefineLM(object, image, CameraMatrix(camera), distortion, rvec, tvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  return RigidFromRodrigues(rvec, tvec);
}

}  // namespace fishmocap
