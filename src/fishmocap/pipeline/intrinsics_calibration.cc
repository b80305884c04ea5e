#include "fishmocap/pipeline/intrinsics_calibration.h"

#include <algorithm>
#include <array>
#include <sstream>
#include <string>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/progress.h"

namespace fishmocap {
namespace {

// The 3×3 grid cell names of the coverage report.
std::string RegionName(int column, int row) {
  static const char* kRows[] = {"top", "middle", "bottom"};
  static const char* kColumns[] = {"left", "centre", "right"};
  return std::string(kRows[row]) + "-" + kColumns[column];
}

}  // namespace

void IntrinsicsCalibrationOptions::Check() const {
  board.Check();
  FISHMOCAP_CHECK(min_corners >= 6) << "min_corners: at least 6";
  FISHMOCAP_CHECK(min_sharpness >= 0) << "min_sharpness: must be >= 0";
  FISHMOCAP_CHECK(min_views >= 3) << "min_views: at least 3";
  FISHMOCAP_CHECK(max_rms_px > 0) << "max_rms_px: must be positive";
}

IntrinsicsCalibration CalibrateIntrinsicsFromImages(const std::vector<std::filesystem::path>& images,
                                                    const IntrinsicsCalibrationOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(!images.empty()) << "no board images given";
  const std::string folder = images.front().parent_path().string();
  IntrinsicsCalibration calibration;
  std::vector<BoardDetection> used;
  std::vector<size_t> used_index;
  int width = 0, height = 0;
  Progress progress("board images", static_cast<int64_t>(images.size()), options.quiet);
  for (const std::filesystem::path& path : images) {
    const Image8 image = ReadImage(path, 1);
    if (width == 0) {
      width = image.width;
      height = image.height;
    } else if (image.width != width || image.height != height) {
      FISHMOCAP_THROW(path.string() << ": image is " << image.width << "x" << image.height << ", the first was " << width
                                    << "x" << height);
    }
    const BoardDetection detection = DetectBoard(image, options.board);
    IntrinsicsViewReport report;
    report.image = path.filename().string();
    report.num_corners = static_cast<int>(detection.pixels.size());
    report.sharpness = detection.sharpness;
    std::ostringstream why;
    if (detection.pixels.empty()) {
      why << "board not found (" << options.board.ToString() << ")";
    } else if (report.num_corners < options.min_corners) {
      why << "too few corners (" << report.num_corners << " < " << options.min_corners << ")";
    } else if (detection.sharpness < options.min_sharpness) {
      why << "blurred (sharpness " << detection.sharpness << " < " << options.min_sharpness << ")";
    }
    report.rejection = why.str();
    if (report.rejection.empty()) {
      used.push_back(detection);
      used_index.push_back(calibration.views.size());
    } else {
      LogInfo("{}: rejected: {}", path.string(), report.rejection);
    }
    calibration.views.push_back(report);
    progress.Advance();
  }
  progress.Finish();
  if (static_cast<int>(used.size()) < options.min_views) {
    std::string rejected;
    for (const IntrinsicsViewReport& view : calibration.views) {
      if (!view.rejection.empty()) rejected += "; " + view.image + ": " + view.rejection;
    }
    FISHMOCAP_THROW(folder << ": too few views: " << used.size() << " of " << images.size()
                           << " board images are usable, need " << options.min_views << rejected);
  }
  calibration.estimate = CalibrateIntrinsics(used, options.board, width, height, options.solver);
  if (calibration.estimate.rms_px > options.max_rms_px) {
    FISHMOCAP_THROW(folder << ": reprojection RMS " << calibration.estimate.rms_px << " px exceeds " << options.max_rms_px
                           << " px: does the board description " << options.board.ToString()
                           << " match the printed board?");
  }
  for (size_t i = 0; i < used.size(); ++i) calibration.views[used_index[i]].rms_px = calibration.estimate.view_rms_px[i];
  std::array<int, 9> counts{};
  for (const BoardDetection& view : used) {
    for (const Eigen::Vector2d& pixel : view.pixels) {
      const int column = std::clamp(static_cast<int>(3 * (pixel.x() + 0.5) / width), 0, 2);
      const int row = std::clamp(static_cast<int>(3 * (pixel.y() + 0.5) / height), 0, 2);
      ++counts[row * 3 + column];
    }
  }
  for (int row = 0; row < 3; ++row) {
    for (int column = 0; column < 3; ++column) {
      if (counts[row * 3 + column] == 0) calibration.uncovered_regions.push_back(RegionName(column, row));
    }
  }
  return calibration;
}

}  // namespace fishmocap
