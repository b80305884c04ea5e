// The observed outer contour of a binary silhouette mask, as sub-pixel
// boundary points (the data side of the reference's contour comparator, its
// section 4.3).
//
// A boundary point is emitted for every pair of 4-neighbouring pixels where a
// foreground pixel meets the background OUTSIDE the silhouette (background
// reached by a flood fill from the image border; holes are not part of the
// outer contour). The point is the crack point midway between the two pixel
// centres. For a mask sampled at pixel centres the true boundary crosses the
// segment between the two centres at a uniformly distributed position, so the
// midpoint is unbiased, whereas the centre of the foreground pixel is biased
// inwards by half a pixel.
//
// Pixels follow docs/conventions.md: the centre of pixel (0,0) is at (0,0),
// u right (column), v down (row). Pixels at the image border have no
// crack point towards the outside of the image: the silhouette is clipped
// there and its true contour is unknown.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fishmocap {

struct ObservedContourOptions {
  // A pixel is foreground when its value is >= threshold (masks are 0/255).
  int threshold = 128;
  // Connectivity of the foreground blobs: 8 (default) or 4. The background
  // flood fill uses the complementary one (4 or 8), so that blobs and
  // background partition the image consistently.
  int connectivity = 8;
  // Blobs with fewer foreground pixels are dropped (segmentation noise), >= 1.
  int min_blob_area = 20;

  // Throws fishmocap::Error for invalid values.
  void Check() const;
};

// One connected foreground blob and its outer contour.
struct ObservedBlob {
  int area = 0;  // foreground pixels (holes excluded)
  // Bounding box of the blob's pixels, inclusive, pixel indices.
  int min_u = 0, min_v = 0, max_u = 0, max_v = 0;
  // Crack points of the outer contour, pixels, in scan order (not ordered
  // along the contour).
  std::vector<Eigen::Vector2d> points;
};

// The blob's pixel box (its inclusive pixel indices as coordinates).
Eigen::AlignedBox2d PixelBox(const ObservedBlob& blob);

// The mean of a blob's contour points (pixels); (0, 0) for a blob without
// points.
Eigen::Vector2d ContourCentroid(const ObservedBlob& blob);

// Whether a pixel (u, v; rounded to the nearest pixel) lies inside the
// blob's outer contour, its holes included: inside its box, with an odd
// number of the contour's crack points between horizontal neighbours on its
// row to its left or to its right (a blob clipped by the image's left or
// right border has none on that side). O(contour points).
bool BlobContains(const ObservedBlob& blob, const Eigen::Vector2d& pixel);

// The blobs of a row-major mask of width × height uint8 pixels
// (mask[v * width + u]), largest area first (ties: first in scan order),
// without those below options.min_blob_area. Throws fishmocap::Error for
// invalid options or sizes.
std::vector<ObservedBlob> ExtractObservedContours(const uint8_t* mask, int width, int height,
                                                  const ObservedContourOptions& options = {});

// The points of all blobs in one list (for a view that shows one fish).
std::vector<Eigen::Vector2d> AllContourPoints(const std::vector<ObservedBlob>& blobs);

}  // namespace fishmocap
