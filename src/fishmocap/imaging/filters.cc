#include "fishmocap/imaging/filters.h"

#include <limits>

#include <opencv2/imgproc.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {

void GaussianBlurInPlace(std::vector<float>* image, int width, int height, int channels, double sigma) {
  FISHMOCAP_CHECK(sigma > 0 && channels >= 1 && channels <= 4);
  FISHMOCAP_CHECK_EQ(image->size(), static_cast<size_t>(width) * height * channels);
  cv::Mat wrapped(height, width, CV_32FC(channels), image->data());
  cv::GaussianBlur(wrapped, wrapped, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT_101);
}

std::vector<float> DistanceToOtherValue(const std::vector<uint8_t>& mask, int width, int height, uint8_t value) {
  FISHMOCAP_CHECK_EQ(mask.size(), static_cast<size_t>(width) * height);
  cv::Mat source(height, width, CV_8U);
  bool any_other = false;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const bool same = mask[static_cast<size_t>(v) * width + u] == value;
      source.at<uint8_t>(v, u) = same ? 255 : 0;
      any_other |= !same;
    }
  }
  if (!any_other) return std::vector<float>(mask.size(), std::numeric_limits<float>::infinity());
  cv::Mat distance;
  cv::distanceTransform(source, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  std::vector<float> result(mask.size());
  for (int v = 0; v < height; ++v) {
    const float* row = distance.ptr<float>(v);
    std::copy(row, row + width, result.begin() + static_cast<size_t>(v) * width);
  }
  return result;
}

}  // namespace fishmocap
