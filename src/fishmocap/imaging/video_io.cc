#include "fishmocap/imaging/video_io.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {

struct VideoWriter::State {
  cv::VideoWriter writer;
};

VideoWriter::VideoWriter(const std::filesystem::path& path, int width, int height, double frames_per_second)
    : state_(std::make_unique<State>()), path_(path), width_(width), height_(height) {
  FISHMOCAP_CHECK(width > 0 && height > 0 && frames_per_second > 0) << "video size and rate must be positive";
  state_->writer.open(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), frames_per_second,
                      cv::Size(width, height));
  if (!state_->writer.isOpened()) FISHMOCAP_THROW(path.string() << ": cannot open an H.264 video for writing");
}

VideoWriter::~VideoWriter() { Close(); }

void VideoWriter::Write(const Image8& rgb) {
  FISHMOCAP_CHECK(rgb.channels == 3 && rgb.width == width_ && rgb.height == height_)
      << path_.string() << ": frames must be " << width_ << "x" << height_ << " RGB";
  const cv::Mat wrapped(rgb.height, rgb.width, CV_8UC3, const_cast<uint8_t*>(rgb.data.data()));
  cv::Mat bgr;
  cv::cvtColor(wrapped, bgr, cv::COLOR_RGB2BGR);
  state_->writer.write(bgr);
}

void VideoWriter::Close() {
  if (state_ && state_->writer.isOpened()) state_->writer.release();
}

}  // namespace fishmocap
