// Reading and writing 8-bit images (PNG, and whatever else OpenCV reads).
// OpenCV is wrapped here; the rest of fishmocap sees Image8.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace fishmocap {

// A row-major 8-bit image with interleaved channels (1 gray, 3 RGB).
struct Image8 {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<uint8_t> data;  // width * height * channels bytes

  Image8() = default;
  Image8(int width_in, int height_in, int channels_in, uint8_t fill = 0)
      : width(width_in),
        height(height_in),
        channels(channels_in),
        data(static_cast<size_t>(width_in) * height_in * channels_in, fill) {}
  uint8_t& At(int x, int y, int channel = 0) { return data[(static_cast<size_t>(y) * width + x) * channels + channel]; }
  uint8_t At(int x, int y, int channel = 0) const {
    return data[(static_cast<size_t>(y) * width + x) * channels + channel];
  }
};

// Writes an image; the format follows the extension (.png recommended).
// Throws fishmocap::Error naming the file when it cannot be written.
void WriteImage(const std::filesystem::path& path, const Image8& image);

// The image as the bytes of a PNG file (gray or RGB).
std::vector<uint8_t> EncodePng(const Image8& image);

// Writes a gray or RGB image as a one-page PDF whose page is the image at
// `dpi` pixels per inch (uncompressed, so prints are exact). Throws
// fishmocap::Error naming the file when it cannot be written.
void WriteImagePdf(const std::filesystem::path& path, const Image8& image, int dpi);

// Reads an image as 8-bit gray (channels = 1) or RGB (channels = 3); 16-bit
// images are scaled to 8 bits. Throws fishmocap::Error naming the file when
// it is missing or unreadable.
Image8 ReadImage(const std::filesystem::path& path, int channels);

// The image at half its size (width / 2 × height / 2, rounded down; an odd
// last column or row is dropped): each pixel the rounded mean of a 2 × 2
// block, per channel. Pixel (u, v) covers pixels 2u, 2u + 1 × 2v, 2v + 1.
Image8 HalveImage(const Image8& image);

}  // namespace fishmocap
