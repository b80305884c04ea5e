// Video files (OpenCV's FFmpeg backend wrapped here): H.264 MP4 writing and
// frame-by-frame reading of anything FFmpeg decodes.
#pragma once

#include <filesystem>
#include <memory>

#include "fishmocap/imaging/image_io.h"

namespace fishmocap {

// Writes RGB frames of one size to an H.264 MP4 file.
class VideoWriter {
 public:
  // Throws fishmocap::Error naming the file when it cannot be opened.
  VideoWriter(const std::filesystem::path& path, int width, int height, double frames_per_second);
  ~VideoWriter();
  // Appends a frame (RGB, the writer's size); throws on a size mismatch.
  void Write(const Image8& rgb);
  // Flushes and closes the file (also done by the destructor).
  void Close();

 private:
  struct State;
  std::unique_ptr<State> state_;
  std::filesystem::path path_;
  int width_, height_;
};

// Reads a video frame by frame.
class VideoReader {
 public:
  // Throws fishmocap::Error naming the file when it is missing or unreadable.
  explicit VideoReader(const std::filesystem::path& path);
  ~VideoReader();
  int width() const { return width_; }
  int height() const { return height_; }
  double frames_per_second() const { return frames_per_second_; }
  // The next frame as RGB; false at the end of the stream or on an undecodable frame.
  bool Read(Image8* rgb);

 private:
  struct State;
  std::unique_ptr<State> state_;
  int width_ = 0, height_ = 0;
  double frames_per_second_ = 0.0;
};

}  // namespace fishmocap
