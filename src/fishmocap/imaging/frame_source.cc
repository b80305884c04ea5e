#include "fishmocap/imaging/frame_source.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Sizes `frame` for width × height × channels (reusing its buffer when the
// size fits) and returns a cv::Mat over its pixels.
cv::Mat Fit(int width, int height, int channels, Image8* frame) {
  if (frame->width != width || frame->height != height || frame->channels != channels) {
    *frame = Image8(width, height, channels);
  }
  return cv::Mat(height, width, CV_8UC(channels), frame->data.data());
}

class VideoFrameSource : public FrameSource {
 public:
  explicit VideoFrameSource(const std::filesystem::path& file) {
    description_ = "video " + file.string();
    if (!std::filesystem::is_regular_file(file)) FISHMOCAP_THROW(file.string() << ": no such video file");
    capture_.open(file.string(), cv::CAP_FFMPEG);
    if (!capture_.isOpened()) FISHMOCAP_THROW(file.string() << ": not a video that FFmpeg can open");
    frames_per_second_ = capture_.get(cv::CAP_PROP_FPS);
    announced_frames_ = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_COUNT));
    if (!(frames_per_second_ > 0)) FISHMOCAP_THROW(file.string() << ": the video has no frame rate");
    interval_msec_ = 1000.0 / frames_per_second_;
    if (!GrabNext() || !capture_.retrieve(decoded_) || decoded_.empty()) {
      FISHMOCAP_THROW(file.string() << ": the first frame does not decode (unsupported codec?)");
    }
    if (decoded_.type() != CV_8UC3) FISHMOCAP_THROW(file.string() << ": the decoder does not deliver 8-bit colour");
    width_ = decoded_.cols;
    height_ = decoded_.rows;
    channels_ = 3;
  }

  FrameInput Read(int index, Image8* frame) override {
    FISHMOCAP_CHECK(index >= requested_) << description_ << ": frames must be read in increasing order";
    requested_ = index;
    while (!ended_ && grabbed_index_ < index) GrabNext();
    if (ended_ && grabbed_index_ < index) return FrameInput::kEnded;
    if (grabbed_index_ > index) return FrameInput::kDropped;
    if (!capture_.retrieve(decoded_) || decoded_.empty() || decoded_.type() != CV_8UC3 || decoded_.cols != width_ ||
        decoded_.rows != height_) {
      return FrameInput::kUnreadable;
    }
    cv::cvtColor(decoded_, Fit(width_, height_, 3, frame), cv::COLOR_BGR2RGB);
    return FrameInput::kOk;
  }

 private:
  // Decodes the next frame (without converting it) and places it by its
  // timestamp: the previous frame's index plus the gap in frame intervals.
  // The interval is the container's nominal one, or the smallest gap seen
  // when that is shorter (containers with dropped frames may report their
  // average rate). Timestamps that do not advance (broken containers, the
  // decoder's last frames) count as the next frame.
  bool GrabNext() {
    if (!capture_.grab()) {
      ended_ = true;
      return false;
    }
    const double msec = capture_.get(cv::CAP_PROP_POS_MSEC);
    if (grabbed_index_ < 0) {
      grabbed_index_ = 0;
    } else {
      const double gap = msec - last_msec_;
      if (gap > 0) interval_msec_ = std::min(interval_msec_, gap);
      grabbed_index_ += std::max(1, static_cast<int>(std::lround(gap / interval_msec_)));
    }
    if (msec > last_msec_ || grabbed_index_ == 0) last_msec_ = msec;
    return true;
  }

  cv::VideoCapture capture_;
  cv::Mat decoded_;  // BGR, as OpenCV decodes
  int grabbed_index_ = -1;  // index of the frame grabbed last
  int requested_ = 0;
  bool ended_ = false;
  double last_msec_ = 0.0;      // timestamp of the last frame that advanced it
  double interval_msec_ = 0.0;  // frame interval
};

// Gray stays gray and colour is BGR (alpha dropped), 8 or 16 bit, turned as
// the file's EXIF orientation says.
constexpr int kReadFlags = cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR;

class ImageFolderSource : public FrameSource {
 public:
  explicit ImageFolderSource(const std::filesystem::path& folder) {
    description_ = "images " + folder.string();
    files_ = ListImageFiles(folder);
    announced_frames_ = static_cast<int>(files_.size());
    const cv::Mat first = cv::imread(files_.front().string(), kReadFlags);
    if (first.empty()) FISHMOCAP_THROW(files_.front().string() << ": not a readable image");
    width_ = first.cols;
    height_ = first.rows;
    channels_ = first.channels() == 1 ? 1 : 3;
    if (first.depth() == CV_16U) {
      double maximum = 0.0;
      cv::minMaxLoc(first.reshape(1), nullptr, &maximum);
      int bits = 8;
      while (bits < 16 && maximum >= (1 << bits)) ++bits;
      scale_16_bit_ = 255.0 / ((1 << bits) - 1);
    }
  }

  FrameInput Read(int index, Image8* frame) override {
    if (index < 0 || index >= static_cast<int>(files_.size())) return FrameInput::kEnded;
    cv::Mat loaded = cv::imread(files_[index].string(), kReadFlags);
    if (loaded.empty() || loaded.cols != width_ || loaded.rows != height_) return FrameInput::kUnreadable;
    if (loaded.depth() == CV_16U) loaded.convertTo(loaded, CV_8U, scale_16_bit_);
    if (loaded.depth() != CV_8U) return FrameInput::kUnreadable;
    cv::Mat pixels = Fit(width_, height_, channels_, frame);
    switch (loaded.channels() * 10 + channels_) {
      case 11: loaded.copyTo(pixels); break;
      case 13: cv::cvtColor(loaded, pixels, cv::COLOR_GRAY2RGB); break;
      case 31: cv::cvtColor(loaded, pixels, cv::COLOR_BGR2GRAY); break;
      case 33: cv::cvtColor(loaded, pixels, cv::COLOR_BGR2RGB); break;
      default: return FrameInput::kUnreadable;
    }
    return FrameInput::kOk;
  }

 private:
  std::vector<std::filesystem::path> files_;
  double scale_16_bit_ = 255.0 / 65535.0;
};

}  // namespace

std::vector<std::filesystem::path> ListImageFiles(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) FISHMOCAP_THROW(folder.string() << ": no such folder");
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    std::string extension = entry.path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
    if (entry.is_regular_file() && (extension == ".png" || extension == ".pgm" || extension == ".tif" ||
                                    extension == ".tiff" || extension == ".jpg" || extension == ".jpeg" ||
                                    extension == ".bmp")) {
      files.push_back(entry.path());
    }
  }
  if (files.empty()) FISHMOCAP_THROW(folder.string() << ": no PNG, TIFF, JPEG, PGM or BMP images in the folder");
  std::sort(files.begin(), files.end());
  return files;
}

const char* FrameInputName(FrameInput input) {
  switch (input) {
    case FrameInput::kOk: return "ok";
    case FrameInput::kDropped: return "dropped";
    case FrameInput::kUnreadable: return "unreadable";
    case FrameInput::kEnded: return "ended";
  }
  return "?";
}

std::unique_ptr<FrameSource> FrameSource::OpenVideo(const std::filesystem::path& file) {
  return std::make_unique<VideoFrameSource>(file);
}

std::unique_ptr<FrameSource> FrameSource::OpenImages(const std::filesystem::path& folder) {
  return std::make_unique<ImageFolderSource>(folder);
}

}  // namespace fishmocap
