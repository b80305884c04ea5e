#include "fishmocap/imaging/image_io.h"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "fishmocap/util/check.h"

namespace fishmocap {

namespace {

// The image as OpenCV wants it written: gray, or BGR.
cv::Mat ForWriting(const Image8& image) {
  FISHMOCAP_CHECK(image.channels == 1 || image.channels == 3) << "1 or 3 channels";
  FISHMOCAP_CHECK_EQ(image.data.size(), static_cast<size_t>(image.width) * image.height * image.channels);
  const cv::Mat wrapped(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
                        const_cast<uint8_t*>(image.data.data()));
  if (image.channels == 1) return wrapped;
  cv::Mat bgr;
  cv::cvtColor(wrapped, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

std::vector<uint8_t> EncodePng(const Image8& image) {
  std::vector<uint8_t> bytes;
  FISHMOCAP_CHECK(cv::imencode(".png", ForWriting(image), bytes)) << "PNG encoding failed";
  return bytes;
}

void WriteImage(const std::filesystem::path& path, const Image8& image) {
  const cv::Mat pixels = ForWriting(image);
  bool written = false;
  try {
    written = cv::imwrite(path.string(), pixels);
  } catch (const cv::Exception& error) {
    FISHMOCAP_THROW(path.string() << ": cannot write the image (" << error.what() << ")");
  }
  if (!written) FISHMOCAP_THROW(path.string() << ": cannot write the image");
}

void WriteImagePdf(const std::filesystem::path& path, const Image8& image, int dpi) {
  FISHMOCAP_CHECK(image.channels == 1 || image.channels == 3) << "1 or 3 channels";
  FISHMOCAP_CHECK(dpi > 0) << "dpi must be positive";
  const double width_pt = image.width * 72.0 / dpi, height_pt = image.height * 72.0 / dpi;
  std::ostringstream content;
  content << width_pt << " 0 0 " << height_pt << " 0 0 cm /Im0 Do";
  const std::string drawing = content.str();
  std::ostringstream image_header;
  image_header << "<< /Type /XObject /Subtype /Image /Width " << image.width << " /Height " << image.height
               << " /ColorSpace " << (image.channels == 1 ? "/DeviceGray" : "/DeviceRGB")
               << " /BitsPerComponent 8 /Length " << image.data.size() << " >>\nstream\n";
  std::ostringstream page;
  page << "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 " << width_pt << " " << height_pt
       << "] /Resources << /XObject << /Im0 5 0 R >> >> /Contents 4 0 R >>";
  const std::vector<std::string> objects = {
      "<< /Type /Catalog /Pages 2 0 R >>", "<< /Type /Pages /Kids [3 0 R] /Count 1 >>", page.str(),
      "<< /Length " + std::to_string(drawing.size()) + " >>\nstream\n" + drawing + "\nendstream",
      image_header.str() + std::string(image.data.begin(), image.data.end()) + "\nendstream"};
  std::string pdf = "%PDF-1.4\n";
  std::vector<size_t> offsets;
  for (size_t i = 0; i < objects.size(); ++i) {
    offsets.push_back(pdf.size());
    pdf += std::to_string(i + 1) + " 0 obj\n" + objects[i] + "\nendobj\n";
  }
  const size_t xref = pdf.size();
  std::ostringstream table;
  table << "xref\n0 " << objects.size() + 1 << "\n0000000000 65535 f \n";
  for (size_t offset : offsets) {
    char entry[24];
    std::snprintf(entry, sizeof(entry), "%010zu 00000 n \n", offset);
    table << entry;
  }
  table << "trailer\n<< /Size " << objects.size() + 1 << " /Root 1 0 R >>\nstartxref\n" << xref << "\n%%EOF\n";
  pdf += table.str();
  std::ofstream stream(path, std::ios::binary);
  if (!stream || !stream.write(pdf.data(), static_cast<std::streamsize>(pdf.size()))) {
    FISHMOCAP_THROW(path.string() << ": cannot write the PDF");
  }
}

Image8 ReadImage(const std::filesystem::path& path, int channels) {
  FISHMOCAP_CHECK(channels == 1 || channels == 3) << "1 or 3 channels";
  if (!std::filesystem::exists(path)) FISHMOCAP_THROW(path.string() << ": no such image file");
  cv::Mat loaded =
      cv::imread(path.string(), cv::IMREAD_ANYDEPTH | (channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR));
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

Image8 HalveImage(const Image8& image) {
  Image8 half(image.width / 2, image.height / 2, image.channels);
  const size_t row = size_t(image.width) * image.channels, channels = size_t(image.channels);
  for (int v = 0; v < half.height; ++v) {
    const uint8_t* top = &image.data[size_t(2 * v) * row];
    const uint8_t* bottom = top + row;
    uint8_t* out = &half.data[size_t(v) * half.width * channels];
    for (int u = 0; u < half.width; ++u) {
      for (size_t c = 0; c < channels; ++c) {
        const size_t left = size_t(2 * u) * channels + c, right = left + channels;
        out[size_t(u) * channels + c] = uint8_t((top[left] + top[right] + bottom[left] + bottom[right] + 2) / 4);
      }
    }
  }
  return half;
}

}  // namespace fishmocap
