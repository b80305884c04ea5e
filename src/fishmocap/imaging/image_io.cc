#include "fishmocap/imaging/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstring>

#include "fishmocap/util/check.h"

namespace fishmocap {

void WriteImage(const std::filesystem::path& path, const Image8& image) {
  FISHMOCAP_CHECK(image.channels == 1 || image.channels == 3) << "1 or 3 channels";
  FISHMOCAP_CHECK_EQ(image.data.size(), static_cast<size_t>(image.width) * image.height * image.channels);
  const cv::Mat wrapped(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
                        const_cast<uint8_t*>(image.data.data()));
  cv::Mat bgr;
  if (image.channels == 3) cv::cvtColor(wrapped, bgr, cv::COLOR_RGB2BGR);
  bool written = false;
  try {
    written = cv::imwrite(path.string(), image.channels == 3 ? bgr : wrapped);
  } catch (const cv::Exception& error) {
    FISHMOCAP_THROW(path.string() << ": cannot write the image (" << error.what() << ")");
  }
  if (!written) FISHMOCAP_THROW(path.string() << ": cannot write the image");
}

Image8 ReadImage(const std::filesystem::path& path, int channels) {
  FISHMOCAP_CHECK(channels == 1 || channels == 3) << "1 or 3 channels";
  if (!std::filesystem::exists(path)) FISHMOCAP_THROW(path.string() << ": no such image file");
  cv::Mat loaded = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | (channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR));
  if (loaded.empty()) FISHMOCAP_THROW(path.string() << ": not a readable image");
  if (loaded.depth() == CV_16U) loaded.convertTo(loaded, CV_8U, 1.0 / 257.0);
  if (channels == 3) cv::cvtColor(loaded, loaded, cv::COLOR_BGR2RGB);
  Image8 image(loaded.cols, loaded.rows, channels);
  for (int y = 0; y < loaded.rows; ++y) {
    std::memcpy(&image.data[static_cast<size_t>(y) * loaded.cols * channels], loaded.ptr(y),
                static_cast<size_t>(loaded.cols) * channels);
  }
  return image;
}

}  // namespace fishmocap
