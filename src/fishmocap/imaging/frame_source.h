// One camera's recording as a sequence of 8-bit frames, in colour (RGB) or
// gray: a video file (anything FFmpeg decodes: mp4, avi, mkv, mov; H.264,
// MJPEG, raw), decoded by libavcodec, or a folder of images (PNG, TIFF, JPEG,
// PGM; 8 or 16 bit).
//
// Frame indices count from the start of the recording. A video's frames are
// placed by their timestamps, so a frame the recorder dropped is reported as
// dropped instead of shifting every later frame by one.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fishmocap/imaging/image_io.h"

namespace fishmocap {

// What Read() found at a frame index.
enum class FrameInput {
  kOk,          // the frame was decoded
  kDropped,     // the video's timestamps skip this frame
  kUnreadable,  // the image file or the video packet could not be decoded
  kEnded,       // past the last readable frame
};
// "ok", "dropped", "unreadable", "ended".
const char* FrameInputName(FrameInput input);

// The image files of a folder (.png, .pgm, .tif, .tiff, .jpg, .jpeg, .bmp, in
// any letter case), sorted by name. Throws fishmocap::Error naming the folder
// when it is missing or holds no image.
std::vector<std::filesystem::path> ListImageFiles(const std::filesystem::path& folder);

class FrameSource {
 public:
  // Opens a video. Throws fishmocap::Error naming the file when it is
  // missing, not a video, or its first frame does not decode.
  static std::unique_ptr<FrameSource> OpenVideo(const std::filesystem::path& file);
  // Opens a folder of images, frame n being the n-th file in name order.
  // 16-bit images are scaled to 8 bits by the smallest power-of-two range that
  // holds the first image's maximum (so 10- and 12-bit data keep their
  // contrast). Throws fishmocap::Error naming the folder when it is missing,
  // holds no image, or its first image is unreadable.
  static std::unique_ptr<FrameSource> OpenImages(const std::filesystem::path& folder);

  virtual ~FrameSource() = default;

  int width() const { return width_; }
  int height() const { return height_; }
  // Frames the container or folder announces; a truncated video delivers fewer.
  int announced_frames() const { return announced_frames_; }
  // Frames per second from the container; 0 for image folders.
  double frames_per_second() const { return frames_per_second_; }
  // "video FILE" or "images FOLDER", for messages.
  const std::string& description() const { return description_; }

  // 3 (RGB) or 1 (gray): what Read delivers. Videos start in colour; an
  // image folder starts with the channels of its first image (gray or colour;
  // alpha is dropped), and later images are converted to them.
  int channels() const { return channels_; }
  // From the next Read on, frames in colour (3) or as their luma (1). A
  // video's luma is its decoder's Y plane, copied without conversion (limited
  // or full range, as the video is coded); a colour image's luma is
  // 0.299 R + 0.587 G + 0.114 B.
  void set_channels(int channels);

  // Reads frame `index` into `frame` (width × height × channels(); its buffer
  // is reused when the size fits), and its luma into `luma` when not null.
  // Indices must not decrease between calls; skipped indices are decoded and
  // discarded. Problems are returned (and reading goes on at the next index),
  // never thrown.
  FrameInput Read(int index, Image8* frame, Image8* luma = nullptr) { return DoRead(index, frame, luma); }

  // About `count` frames spread evenly over the recording, read as cheaply as
  // it allows, for a background model: a video whose index lists at least 3
  // keyframes gives up to `count` of them, each reached by a seek and decoded
  // alone; other videos are decoded in order without the frames that nothing
  // references (which need no decoding), keeping the first frame at or after
  // each of `count` indices spread evenly; image folders read `count` files. Frames as Read gives them (and their luma
  // when `luma` is not null); unreadable ones are left out. Returns the
  // recording indices of the frames kept. Call it on a fresh source, before
  // any Read.
  virtual std::vector<int> ReadSpread(int count, std::vector<Image8>* frames, std::vector<Image8>* luma);

 protected:
  virtual FrameInput DoRead(int index, Image8* frame, Image8* luma) = 0;

  int width_ = 0, height_ = 0, channels_ = 3;
  int announced_frames_ = 0;
  double frames_per_second_ = 0.0;
  std::string description_;
};

}  // namespace fishmocap
