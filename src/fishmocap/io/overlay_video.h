// Overlay videos of a capture run (reference Figures 4 and 8): per camera, an
// H.264 MP4 of the input frames with the observed contour, the fitted model's
// contour, the fish ids and each frame's status drawn on them.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/track/track_status.h"

namespace fishmocap {

class VideoWriter;

// What to draw for one fish in one view.
struct OverlayFish {
  int id = 0;
  TrackStatus status = TrackStatus::kOk;              // the frame's status for this fish
  double rms_px = 0.0;                                // the fit's rms contour distance
  std::vector<Eigen::Vector2d> observed;              // observed contour points it was fitted to
  std::vector<std::vector<Eigen::Vector2d>> fitted;   // fitted model contour polylines
};

class OverlayWriter {
 public:
  // Creates `folder` and opens folder/<camera>.mp4 of the given size at the
  // given rate. Throws fishmocap::Error naming the file when it cannot be written.
  OverlayWriter(const std::filesystem::path& folder, const std::string& camera, int width, int height,
                double frames_per_second);
  ~OverlayWriter();

  // Appends one frame: the input frame (gray or RGB), drawn in gray so that
  // the contours' colours stand out (black when it is empty: no input),
  // observed points in green, rejected blobs' points (`other`) in magenta,
  // fitted contours in red, and a caption with the frame number, `input`
  // (the camera's input status) and each fish's id, status and rms error.
  void Write(const Image8& input_frame, int frame, const std::string& input, const std::vector<OverlayFish>& fish,
             const std::vector<Eigen::Vector2d>& other);

 private:
  std::unique_ptr<VideoWriter> writer_;
  int width_, height_;
};

}  // namespace fishmocap
