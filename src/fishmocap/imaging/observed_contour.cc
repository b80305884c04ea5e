#include "fishmocap/imaging/observed_contour.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {

void ObservedContourOptions::Check() const {
  FISHMOCAP_CHECK(threshold >= 1 && threshold <= 255) << "threshold must be 1 … 255, got " << threshold;
  FISHMOCAP_CHECK(connectivity == 4 || connectivity == 8) << "connectivity must be 4 or 8, got " << connectivity;
  FISHMOCAP_CHECK_GE(min_blob_area, 1) << "min_blob_area must be >= 1";
}

namespace {

// The blobs of `foreground` (CV_8UC1, 255 = foreground; the window of the mask
// around its foreground, grown by one background pixel where the image allows,
// whose top-left pixel is `origin` in the image), with at least
// options.min_blob_area pixels, in scan order of their first pixel, in image
// coordinates. The background connected to the window's border (by the
// complementary connectivity) is the outside.
std::vector<ObservedBlob> ExtractInWindow(const cv::Mat& foreground, const cv::Point& origin,
                                          const ObservedContourOptions& options) {
  // Scratch images of the calling thread, reused from frame to frame.
  thread_local cv::Mat background, blob_labels, stats, centroids, background_labels;
  thread_local std::vector<char> outside;    // per background label
  thread_local std::vector<int> blob_index;  // per blob label: index in the result, or -1
  const int width = foreground.cols, height = foreground.rows;
  const int num_labels =
      cv::connectedComponentsWithStats(foreground, blob_labels, stats, centroids, options.connectivity, CV_32S);
  cv::compare(foreground, 0, background, cv::CMP_EQ);
  const int num_background = cv::connectedComponents(background, background_labels, 12 - options.connectivity, CV_32S);
  // Background label 0 marks the foreground pixels: never outside.
  outside.assign(num_background, 0);
  for (int u = 0; u < width; ++u) {
    outside[background_labels.at<int>(0, u)] = 1;
    outside[background_labels.at<int>(height - 1, u)] = 1;
  }
  for (int v = 0; v < height; ++v) {
    outside[background_labels.at<int>(v, 0)] = 1;
    outside[background_labels.at<int>(v, width - 1)] = 1;
  }
  outside[0] = 0;

  // Crack points towards the outside, in scan order; neighbours (du, dv) in
  // the order +u, -u, +v, -v.
  std::vector<ObservedBlob> blobs;
  blob_index.assign(num_labels, -1);
  for (int v = 0; v < height; ++v) {
    const int* row = blob_labels.ptr<int>(v);
    const int* background_row = background_labels.ptr<int>(v);
    const int* background_above = v > 0 ? background_labels.ptr<int>(v - 1) : nullptr;
    const int* background_below = v + 1 < height ? background_labels.ptr<int>(v + 1) : nullptr;
    for (int u = 0; u < width; ++u) {
      const int label = row[u];
      if (label == 0 || stats.at<int>(label, cv::CC_STAT_AREA) < options.min_blob_area) continue;
      if (blob_index[label] < 0) {
        blob_index[label] = static_cast<int>(blobs.size());
        ObservedBlob& blob = blobs.emplace_back();
        blob.area = stats.at<int>(label, cv::CC_STAT_AREA);
        blob.min_u = origin.x + stats.at<int>(label, cv::CC_STAT_LEFT);
        blob.min_v = origin.y + stats.at<int>(label, cv::CC_STAT_TOP);
        blob.max_u = blob.min_u + stats.at<int>(label, cv::CC_STAT_WIDTH) - 1;
        blob.max_v = blob.min_v + stats.at<int>(label, cv::CC_STAT_HEIGHT) - 1;
      }
      std::vector<Eigen::Vector2d>& points = blobs[blob_index[label]].points;
      const double image_u = origin.x + u, image_v = origin.y + v;
      if (u + 1 < width && outside[background_row[u + 1]]) points.emplace_back(image_u + 0.5, image_v);
      if (u > 0 && outside[background_row[u - 1]]) points.emplace_back(image_u - 0.5, image_v);
      if (background_below && outside[background_below[u]]) points.emplace_back(image_u, image_v + 0.5);
      if (background_above && outside[background_above[u]]) points.emplace_back(image_u, image_v - 0.5);
    }
  }
  return blobs;
}

}  // namespace

std::vector<ObservedBlob> ExtractObservedContours(const uint8_t* mask, int width, int height,
                                                  const ObservedContourOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(width > 0 && height > 0) << "mask size " << width << "×" << height;
  FISHMOCAP_CHECK(mask != nullptr) << "null mask";
  // Only the window around the foreground (grown by one background pixel) is
  // labelled: everything outside it is background connected to the border.
  thread_local cv::Mat foreground;
  cv::compare(cv::Mat(height, width, CV_8UC1, const_cast<uint8_t*>(mask)), options.threshold, foreground,
              cv::CMP_GE);
  const cv::Rect box = cv::boundingRect(foreground);
  if (box.empty()) return {};
  const cv::Rect window =
      cv::Rect(box.x - 1, box.y - 1, box.width + 2, box.height + 2) & cv::Rect(0, 0, width, height);
  std::vector<ObservedBlob> blobs = ExtractInWindow(foreground(window), window.tl(), options);
  std::stable_sort(blobs.begin(), blobs.end(),
                   [](const ObservedBlob& a, const ObservedBlob& b) { return a.area > b.area; });
  return blobs;
}

std::vector<Eigen::Vector2d> AllContourPoints(const std::vector<ObservedBlob>& blobs) {
  std::vector<Eigen::Vector2d> points;
  for (const ObservedBlob& blob : blobs) points.insert(points.end(), blob.points.begin(), blob.points.end());
  return points;
}

Eigen::AlignedBox2d PixelBox(const ObservedBlob& blob) {
  return Eigen::AlignedBox2d(Eigen::Vector2d(blob.min_u, blob.min_v), Eigen::Vector2d(blob.max_u, blob.max_v));
}

Eigen::Vector2d ContourCentroid(const ObservedBlob& blob) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& point : blob.points) sum += point;
  return blob.points.empty() ? sum : Eigen::Vector2d(sum / static_cast<double>(blob.points.size()));
}

bool BlobContains(const ObservedBlob& blob, const Eigen::Vector2d& pixel) {
  const double u = std::round(pixel.x()), v = std::round(pixel.y());
  if (u < blob.min_u || u > blob.max_u || v < blob.min_v || v > blob.max_v) return false;
  int left = 0, right = 0;
  for (const Eigen::Vector2d& point : blob.points) {
    // A crack between horizontal neighbours lies on a pixel row, half-way
    // between two columns.
    if (point.y() != v || point.x() == std::round(point.x())) continue;
    (point.x() < u ? left : right) += 1;
  }
  return left % 2 == 1 || right % 2 == 1;
}

}  // namespace fishmocap
