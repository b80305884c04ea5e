// Image filters the rest of fishmocap needs (OpenCV wrapped here).
#pragma once

#include <cstdint>
#include <vector>

namespace fishmocap {

// Gaussian blur, in place, of a row-major float image with `channels`
// interleaved channels; sigma in pixels (> 0). Borders reflect.
void GaussianBlurInPlace(std::vector<float>* image, int width, int height, int channels, double sigma);

// For every pixel whose value in the row-major 8-bit `mask` equals `value`,
// the exact Euclidean distance (pixels) to the nearest pixel whose value
// differs; 0 for the other pixels. +infinity everywhere when every pixel
// equals `value`.
std::vector<float> DistanceToOtherValue(const std::vector<uint8_t>& mask, int width, int height, uint8_t value);

}  // namespace fishmocap
