// Video files written through OpenCV's FFmpeg backend: H.264 MP4. Videos are
// read by FrameSource (frame_source.h).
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

}  // namespace fishmocap
