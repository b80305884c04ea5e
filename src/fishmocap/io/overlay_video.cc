#include "fishmocap/io/overlay_video.h"

#include <cstdio>

#include <Eigen/Geometry>

#include "fishmocap/imaging/draw.h"
#include "fishmocap/imaging/video_io.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

OverlayWriter::OverlayWriter(const std::filesystem::path& folder, const std::string& camera, int width, int height,
                             double frames_per_second)
    : width_(width), height_(height) {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) FISHMOCAP_THROW(folder.string() << ": cannot create the overlay folder (" << error.message() << ")");
  writer_ = std::make_unique<VideoWriter>(folder / (camera + ".mp4"), width, height, frames_per_second);
}

OverlayWriter::~OverlayWriter() = default;

void OverlayWriter::Write(const Image8& input_frame, int frame, const std::string& input,
                          const std::vector<OverlayFish>& fish, const std::vector<Eigen::Vector2d>& other) {
  Image8 image(width_, height_, 3, 0);
  if (!input_frame.data.empty()) {
    const int channels = input_frame.channels;
    FISHMOCAP_CHECK((channels == 1 || channels == 3) && input_frame.width == width_ && input_frame.height == height_)
        << "overlay frames must be " << width_ << "x" << height_ << ", gray or RGB";
    for (size_t i = 0; i < image.data.size() / 3; ++i) {
      const uint8_t* pixel = input_frame.data.data() + channels * i;
      // Rec. 601 luma in 8-bit fixed point.
      const uint8_t luma =
          channels == 1 ? pixel[0] : static_cast<uint8_t>((77 * pixel[0] + 150 * pixel[1] + 29 * pixel[2] + 128) >> 8);
      for (int c = 0; c < 3; ++c) image.data[3 * i + c] = luma;
    }
  }
  const double text_height = std::max(12.0, height_ / 45.0);
  const double dot = std::max(1.0, height_ / 900.0);
  DrawDots(other, {255, 0, 255}, dot, &image);
  std::string caption = "frame " + std::to_string(frame) + "  input " + input;
  std::vector<Eigen::AlignedBox2d> labels;  // where ids were drawn (about text_height per character)
  for (const OverlayFish& one : fish) {
    DrawDots(one.observed, {40, 255, 60}, dot, &image);
    for (const std::vector<Eigen::Vector2d>& line : one.fitted) DrawPolyline(line, false, {255, 40, 40}, dot, &image);
    char rms[32];
    std::snprintf(rms, sizeof(rms), "%.2f", one.rms_px);
    caption += "  fish " + std::to_string(one.id) + ": " + one.status + " rms " + rms + " px";
    // The id above the fish's own fitted contour (fish merged into one blob
    // share their observed points), else above its observed points.
    Eigen::AlignedBox2d box;
    for (const std::vector<Eigen::Vector2d>& line : one.fitted) {
      for (const Eigen::Vector2d& p : line) box.extend(p);
    }
    if (box.isEmpty()) {
      for (const Eigen::Vector2d& p : one.observed) box.extend(p);
    }
    if (!box.isEmpty()) {
      // Moved right past the ids already drawn there (fish seen one behind the other).
      const std::string id = std::to_string(one.id);
      const double width = text_height * static_cast<double>(id.size());
      Eigen::Vector2d at = box.min() - Eigen::Vector2d(0, 6);
      for (bool moved = true; moved;) {
        moved = false;
        for (const Eigen::AlignedBox2d& label : labels) {
          if (label.intersects(Eigen::AlignedBox2d(at, at + Eigen::Vector2d(width, text_height)))) {
            at.x() = label.max().x() + 0.3 * text_height;
            moved = true;
          }
        }
      }
      labels.emplace_back(at, at + Eigen::Vector2d(width, text_height));
      DrawText(id, at, {255, 255, 0}, text_height, &image, true);
    }
  }
  DrawText(caption, {text_height * 0.5, text_height * 1.5}, {255, 255, 255}, text_height, &image, true);
  DrawText("green: observed  red: fitted model  magenta: rejected blobs", {text_height * 0.5, height_ - text_height * 0.6},
           {220, 220, 220}, text_height * 0.8, &image, true);
  writer_->Write(image);
}

}  // namespace fishmocap
