#include "fishmocap/imaging/draw.h"

#include <opencv2/imgproc.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {

void DrawPolyline(const std::vector<Eigen::Vector2d>& points, bool closed, const Rgb& color, double width,
                  Image8* image) {
  FISHMOCAP_CHECK(image->channels == 3) << "an RGB image";
  if (points.size() < 2) return;
  constexpr int kShift = 4;  // sub-pixel bits
  std::vector<cv::Point> fixed;
  for (const Eigen::Vector2d& p : points) {
    fixed.emplace_back(cvRound(p.x() * (1 << kShift)), cvRound(p.y() * (1 << kShift)));
  }
  cv::Mat wrapped(image->height, image->width, CV_8UC3, image->data.data());
  cv::polylines(wrapped, std::vector<std::vector<cv::Point>>{fixed}, closed, cv::Scalar(color[0], color[1], color[2]),
                std::max(1, static_cast<int>(std::lround(width))), cv::LINE_AA, kShift);
}

namespace {
constexpr double kSimplexHeight = 22.0;  // pixels of a capital at font scale 1
int TextThickness(double height_px) { return std::max(1, static_cast<int>(std::lround(height_px / 12.0))); }
}  // namespace

double TextWidth(const std::string& text, double height_px) {
  int baseline = 0;
  return cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, height_px / kSimplexHeight, TextThickness(height_px) + 2,
                         &baseline)
      .width;
}

void DrawText(const std::string& text, const Eigen::Vector2d& origin, const Rgb& color, double height_px,
              Image8* image, bool outlined) {
  FISHMOCAP_CHECK(image->channels == 1 || image->channels == 3) << "a gray or RGB image";
  cv::Mat wrapped(image->height, image->width, image->channels == 1 ? CV_8UC1 : CV_8UC3, image->data.data());
  const double scale = height_px / kSimplexHeight;
  const int thickness = TextThickness(height_px);
  const cv::Point at(cvRound(origin.x()), cvRound(origin.y()));
  if (outlined) {
    cv::putText(wrapped, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar::all(0), thickness + 2, cv::LINE_AA);
  }
  cv::putText(wrapped, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(color[0], color[1], color[2]), thickness,
              cv::LINE_AA);
}

void DrawDots(const std::vector<Eigen::Vector2d>& points, const Rgb& color, double radius_px, Image8* image) {
  FISHMOCAP_CHECK(image->channels == 3) << "an RGB image";
  constexpr int kShift = 4;  // sub-pixel bits
  cv::Mat wrapped(image->height, image->width, CV_8UC3, image->data.data());
  const int radius = std::max(1, static_cast<int>(std::lround(radius_px * (1 << kShift))));
  for (const Eigen::Vector2d& p : points) {
    cv::circle(wrapped, cv::Point(cvRound(p.x() * (1 << kShift)), cvRound(p.y() * (1 << kShift))), radius,
               cv::Scalar(color[0], color[1], color[2]), cv::FILLED, cv::LINE_AA, kShift);
  }
}

void TintCoverage(const std::vector<uint8_t>& coverage, const Rgb& color, double opacity, Image8* image) {
  FISHMOCAP_CHECK(image->channels == 3 && coverage.size() == static_cast<size_t>(image->width) * image->height)
      << "an RGB image and a coverage image of its size";
  for (size_t i = 0; i < coverage.size(); ++i) {
    if (coverage[i] == 0) continue;
    const double alpha = opacity * coverage[i] / 255.0;
    for (int c = 0; c < 3; ++c) {
      uint8_t& value = image->data[3 * i + c];
      value = static_cast<uint8_t>(std::lround((1 - alpha) * value + alpha * color[c]));
    }
  }
}

}  // namespace fishmocap
