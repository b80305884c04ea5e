#include "fishmocap/imaging/observed_contour.h"

#include <algorithm>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Pixel classes of the labelling.
constexpr int kForegroundUnlabelled = -1;
constexpr int kInteriorBackground = -2;  // background not reached from the border (holes)
constexpr int kOutside = -3;             // background connected to the image border

}  // namespace

void ObservedContourOptions::Check() const {
  FISHMOCAP_CHECK(threshold >= 1 && threshold <= 255) << "threshold must be 1 … 255, got " << threshold;
  FISHMOCAP_CHECK(connectivity == 4 || connectivity == 8) << "connectivity must be 4 or 8, got " << connectivity;
  FISHMOCAP_CHECK_GE(min_blob_area, 1) << "min_blob_area must be >= 1";
}

namespace {

// The labelling on a whole image (the mask's window around its foreground).
std::vector<ObservedBlob> ExtractInImage(const uint8_t* mask, int width, int height,
                                         const ObservedContourOptions& options) {
  const int num_pixels = width * height;
  // label >= 0: blob index; otherwise one of the classes above.
  std::vector<int> label(num_pixels);
  for (int i = 0; i < num_pixels; ++i) label[i] = mask[i] >= options.threshold ? kForegroundUnlabelled : kInteriorBackground;

  // Neighbour offsets (du, dv): the first four are the 4-neighbours.
  const int offsets[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
  const int background_neighbours = options.connectivity == 8 ? 4 : 8;
  const int foreground_neighbours = options.connectivity;

  // Flood fill of the background from the border.
  std::vector<int> stack;
  auto push_outside = [&](int u, int v) {
    const int i = v * width + u;
    if (label[i] == kInteriorBackground) {
      label[i] = kOutside;
      stack.push_back(i);
    }
  };
  for (int u = 0; u < width; ++u) {
    push_outside(u, 0);
    push_outside(u, height - 1);
  }
  for (int v = 0; v < height; ++v) {
    push_outside(0, v);
    push_outside(width - 1, v);
  }
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int u = i % width, v = i / width;
    for (int k = 0; k < background_neighbours; ++k) {
      const int nu = u + offsets[k][0], nv = v + offsets[k][1];
      if (nu >= 0 && nu < width && nv >= 0 && nv < height) push_outside(nu, nv);
    }
  }

  // Foreground blobs, and their crack points towards the outside.
  std::vector<ObservedBlob> blobs;
  for (int start = 0; start < num_pixels; ++start) {
    if (label[start] != kForegroundUnlabelled) continue;
    const int blob_index = static_cast<int>(blobs.size());
    ObservedBlob blob;
    blob.min_u = blob.max_u = start % width;
    blob.min_v = blob.max_v = start / width;
    label[start] = blob_index;
    stack.push_back(start);
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      const int u = i % width, v = i / width;
      ++blob.area;
      blob.min_u = std::min(blob.min_u, u);
      blob.max_u = std::max(blob.max_u, u);
      blob.min_v = std::min(blob.min_v, v);
      blob.max_v = std::max(blob.max_v, v);
      for (int k = 0; k < foreground_neighbours; ++k) {
        const int nu = u + offsets[k][0], nv = v + offsets[k][1];
        if (nu < 0 || nu >= width || nv < 0 || nv >= height) continue;
        const int j = nv * width + nu;
        if (label[j] == kForegroundUnlabelled) {
          label[j] = blob_index;
          stack.push_back(j);
        }
      }
    }
    blobs.push_back(std::move(blob));
  }
  // Crack points in scan order, so each blob's list is deterministic.
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const int i = v * width + u;
      if (label[i] < 0) continue;
      ObservedBlob& blob = blobs[label[i]];
      for (int k = 0; k < 4; ++k) {
        const int nu = u + offsets[k][0], nv = v + offsets[k][1];
        if (nu < 0 || nu >= width || nv < 0 || nv >= height) continue;
        if (label[nv * width + nu] == kOutside) {
          blob.points.emplace_back(u + 0.5 * offsets[k][0], v + 0.5 * offsets[k][1]);
        }
      }
    }
  }
  return blobs;
}

}  // namespace

std::vector<ObservedBlob> ExtractObservedContours(const uint8_t* mask, int width, int height,
                                                  const ObservedContourOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(width > 0 && height > 0) << "mask size " << width << "×" << height;
  FISHMOCAP_CHECK(mask != nullptr) << "null mask";
  // Only the window around the foreground (grown by one background pixel) is
  // labelled: everything outside it is background connected to the border.
  int min_u = width, max_u = -1, min_v = height, max_v = -1;
  for (int v = 0; v < height; ++v) {
    const uint8_t* row = mask + static_cast<size_t>(v) * width;
    for (int u = 0; u < width; ++u) {
      if (row[u] < options.threshold) continue;
      min_u = std::min(min_u, u), max_u = std::max(max_u, u);
      min_v = std::min(min_v, v), max_v = std::max(max_v, v);
    }
  }
  if (max_u < 0) return {};
  const int u0 = std::max(0, min_u - 1), u1 = std::min(width - 1, max_u + 1);
  const int v0 = std::max(0, min_v - 1), v1 = std::min(height - 1, max_v + 1);
  const int window_width = u1 - u0 + 1, window_height = v1 - v0 + 1;
  std::vector<uint8_t> window(static_cast<size_t>(window_width) * window_height);
  for (int v = v0; v <= v1; ++v) {
    std::copy(mask + static_cast<size_t>(v) * width + u0, mask + static_cast<size_t>(v) * width + u1 + 1,
              window.begin() + static_cast<size_t>(v - v0) * window_width);
  }
  std::vector<ObservedBlob> blobs = ExtractInImage(window.data(), window_width, window_height, options);
  for (ObservedBlob& blob : blobs) {
    blob.min_u += u0, blob.max_u += u0, blob.min_v += v0, blob.max_v += v0;
    for (Eigen::Vector2d& point : blob.points) point += Eigen::Vector2d(u0, v0);
  }
  blobs.erase(std::remove_if(blobs.begin(), blobs.end(),
                             [&](const ObservedBlob& blob) { return blob.area < options.min_blob_area; }),
              blobs.end());
  std::stable_sort(blobs.begin(), blobs.end(),
                   [](const ObservedBlob& a, const ObservedBlob& b) { return a.area > b.area; });
  return blobs;
}

std::vector<Eigen::Vector2d> AllContourPoints(const std::vector<ObservedBlob>& blobs) {
  std::vector<Eigen::Vector2d> points;
  for (const ObservedBlob& blob : blobs) points.insert(points.end(), blob.points.begin(), blob.points.end());
  return points;
}

}  // namespace fishmocap
