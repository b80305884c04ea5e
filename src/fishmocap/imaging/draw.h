// Drawing on 8-bit images (OpenCV wrapped here): contours and tinted masks
// for overlays and the render command.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/imaging/image_io.h"

namespace fishmocap {

using Rgb = std::array<uint8_t, 3>;

// Draws an anti-aliased polyline (pixel coordinates, OpenCV convention, sub-
// pixel accurate) of the given width in pixels on an RGB image.
void DrawPolyline(const std::vector<Eigen::Vector2d>& points, bool closed, const Rgb& color, double width,
                  Image8* image);

// Draws one line of text (ASCII, OpenCV's Hershey simplex font) with its
// baseline's left end at `origin` (pixels), capitals `height_px` tall, on a
// gray (the colour's first channel) or RGB image; `outlined` adds a black
// outline so that it reads on any picture.
void DrawText(const std::string& text, const Eigen::Vector2d& origin, const Rgb& color, double height_px,
              Image8* image, bool outlined = false);

// The width in pixels of `text` drawn by DrawText at `height_px`.
double TextWidth(const std::string& text, double height_px);

// Draws a filled dot of `radius_px` at each point (RGB image).
void DrawDots(const std::vector<Eigen::Vector2d>& points, const Rgb& color, double radius_px, Image8* image);

// Blends `color` into the RGB image where the coverage image (same size, 0 …
// 255) is positive, in proportion to coverage × opacity (0 … 1).
void TintCoverage(const std::vector<uint8_t>& coverage, const Rgb& color, double opacity, Image8* image);

}  // namespace fishmocap
