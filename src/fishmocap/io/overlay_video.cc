#include "fishmocap/io/overlay_video.h"

#include <algorithm>
#include <cstdio>
#include <map>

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
  // Sizes follow the frame (the caption) and each fish's size in pixels (its
  // lines and label), so that 40 guppies of 50 px in a 2304² frame read as
  // well as one fish of 200 px in 1080p.
  const double text_height = std::max(12.0, height_ / 45.0);
  const double largest_dot = std::max(1.0, height_ / 900.0);
  DrawDots(other, {255, 0, 255}, largest_dot, &image);
  std::vector<std::string> caption = {"frame " + std::to_string(frame) + "  input " + input};
  std::map<std::string, int> per_status;
  std::vector<Eigen::AlignedBox2d> labels;  // where ids were drawn
  for (const OverlayFish& one : fish) {
    Eigen::AlignedBox2d box;  // the fish's own fitted contour, else its observed points
    for (const std::vector<Eigen::Vector2d>& line : one.fitted) {
      for (const Eigen::Vector2d& p : line) box.extend(p);
    }
    if (box.isEmpty()) {
      for (const Eigen::Vector2d& p : one.observed) box.extend(p);
    }
    const double size_px = box.isEmpty() ? 0.0 : box.sizes().maxCoeff();
    const double dot = std::clamp(size_px / 150.0, 0.5, largest_dot);
    DrawDots(one.observed, {40, 255, 60}, dot, &image);
    for (const std::vector<Eigen::Vector2d>& line : one.fitted) DrawPolyline(line, false, {255, 40, 40}, dot, &image);
    char rms[32];
    std::snprintf(rms, sizeof(rms), "%.2f", one.rms_px);
    const std::string status(TrackStatusName(one.status));
    caption.push_back("fish " + std::to_string(one.id) + ": " + status + " rms " + rms + " px");
    ++per_status[status];
    if (box.isEmpty()) continue;
    // The id by the fish, at most its size tall: with its status unless that
    // is ok or depth_uncertain (the usual one for a camera alone). Above the
    // fish, else below, right or left of it where no id drawn before is;
    // above when all are taken (ids stay by their fish, even overlapping).
    const bool usual = one.status == TrackStatus::kOk || one.status == TrackStatus::kDepthUncertain;
    const std::string id = std::to_string(one.id) + (usual ? "" : " " + status);
    const double label_height = std::clamp(0.4 * size_px, 8.0, text_height);
    const double width = TextWidth(id, label_height), gap = 0.3 * label_height;
    const std::vector<Eigen::Vector2d> places = {
        {box.min().x(), box.min().y() - gap},                         // above (text baseline)
        {box.min().x(), box.max().y() + gap + label_height},          // below
        {box.max().x() + gap, box.center().y() + 0.5 * label_height},  // right
        {box.min().x() - gap - width, box.center().y() + 0.5 * label_height}};  // left
    Eigen::Vector2d at = places.front();
    for (const Eigen::Vector2d& place : places) {
      const Eigen::AlignedBox2d here(place - Eigen::Vector2d(0, label_height), place + Eigen::Vector2d(width, 0));
      if (std::none_of(labels.begin(), labels.end(), [&](const Eigen::AlignedBox2d& l) { return l.intersects(here); })) {
        at = place;
        break;
      }
    }
    labels.emplace_back(at - Eigen::Vector2d(0, label_height), at + Eigen::Vector2d(width, 0));
    DrawText(id, at, {255, 255, 0}, label_height, &image, true);
  }
  // The caption in lines that fit the frame, at most a fifth of its height:
  // every fish's status and rms, or with many fish the counts per status.
  auto wrap = [&](const std::vector<std::string>& items, double height_px) {
    std::vector<std::string> lines;
    for (const std::string& item : items) {
      if (!lines.empty() && TextWidth(lines.back() + "  " + item, height_px) <= 0.96 * width_) {
        lines.back() += "  " + item;
      } else {
        lines.push_back(item);
      }
    }
    return lines;
  };
  std::vector<std::string> lines = wrap(caption, text_height);
  if (1.5 * text_height * double(lines.size()) > 0.2 * height_) {
    std::vector<std::string> summary = {caption.front()};
    for (const auto& [status, count] : per_status) summary.push_back(std::to_string(count) + " fish " + status);
    lines = wrap(summary, text_height);
  }
  for (size_t k = 0; k < lines.size(); ++k) {
    DrawText(lines[k], {text_height * 0.5, text_height * (1.5 + 1.5 * double(k))}, {255, 255, 255}, text_height, &image,
             true);
  }
  const std::string legend = "green: observed  red: fitted model  magenta: rejected blobs";
  const double legend_height = std::min(0.8 * text_height, 0.8 * text_height * 0.96 * width_ / TextWidth(legend, 0.8 * text_height));
  DrawText(legend, {text_height * 0.5, height_ - text_height * 0.6}, {220, 220, 220}, legend_height, &image, true);
  writer_->Write(image);
}

}  // namespace fishmocap
