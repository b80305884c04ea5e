#include "fishmocap/imaging/marker_layout.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/imaging/draw.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

struct FaceFrame {
  Eigen::Vector3d origin;  // the outer face's lower-left corner as a viewer outside sees it
  Eigen::Vector3d right;   // unit, to the viewer's right
  Eigen::Vector3d up;      // unit, the viewer's up
  double width, height;    // metres along right and up
};

// A marker whose lower-left corner is at (a, b) metres in a face frame.
TankMarker MarkerOnFace(int id, const FaceFrame& face, double a, double b, double size) {
  const Eigen::Vector3d lower_left = face.origin + a * face.right + b * face.up;
  TankMarker marker;
  marker.id = id;
  marker.corners = {lower_left + size * face.up, lower_left + size * (face.up + face.right),
                    lower_left + size * face.right, lower_left};
  return marker;
}

void AddCornerMarkers(int first_id, const FaceFrame& face, double size, double gap, std::vector<TankMarker>* out) {
  const double right = face.width - gap - size, top = face.height - gap - size;
  out->push_back(MarkerOnFace(first_id + 0, face, gap, top, size));
  out->push_back(MarkerOnFace(first_id + 1, face, right, top, size));
  out->push_back(MarkerOnFace(first_id + 2, face, right, gap, size));
  out->push_back(MarkerOnFace(first_id + 3, face, gap, gap, size));
}

}  // namespace

const TankMarker* MarkerLayout::Find(int id) const {
  for (const TankMarker& marker : markers) {
    if (marker.id == id) return &marker;
  }
  return nullptr;
}

MarkerLayout DefaultMarkerLayout(const Tank& tank, double marker_size) {
  FISHMOCAP_CHECK(marker_size > 0) << "marker size must be positive";
  const double t = tank.glass_thickness, w = tank.inner_size.x(), d = tank.inner_size.y(), h = tank.inner_size.z();
  constexpr double kGap = 0.003;  // from the pane's outer edges, metres
  FISHMOCAP_CHECK(2 * (marker_size + kGap) < std::min({w, d, h}))
      << "markers of " << marker_size << " m do not fit twice on the tank's smallest side";
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(), z = Eigen::Vector3d::UnitZ();
  const double outer_w = w + 2 * t, outer_d = d + 2 * t, outer_h = h + t;
  MarkerLayout layout;
  layout.marker_size = marker_size;
  AddCornerMarkers(0, {{-t, -t, -t}, x, z, outer_w, outer_h}, marker_size, kGap, &layout.markers);           // front
  AddCornerMarkers(4, {{w + t, d + t, -t}, -x, z, outer_w, outer_h}, marker_size, kGap, &layout.markers);    // back
  AddCornerMarkers(8, {{-t, d + t, -t}, -y, z, outer_d, outer_h}, marker_size, kGap, &layout.markers);       // left
  AddCornerMarkers(12, {{w + t, -t, -t}, y, z, outer_d, outer_h}, marker_size, kGap, &layout.markers);       // right
  // Tabs at the top: up on the print is +y (towards the back).
  const double left = -t - kGap - marker_size, right = w + t + kGap;
  const double front = -t, back = d + t - marker_size;
  const FaceFrame top{{0, 0, h}, x, y, 0, 0};
  layout.markers.push_back(MarkerOnFace(16, top, left, back, marker_size));
  layout.markers.push_back(MarkerOnFace(17, top, right, back, marker_size));
  layout.markers.push_back(MarkerOnFace(18, top, right, front, marker_size));
  layout.markers.push_back(MarkerOnFace(19, top, left, front, marker_size));
  return layout;
}

Image8 DrawMarkerSheet(const MarkerLayout& layout, int dpi) {
  FISHMOCAP_CHECK(dpi >= 72 && dpi <= 1200) << "dpi: 72 … 1200";
  const double pixels_per_metre = dpi / 0.0254;
  const int marker_pixels = static_cast<int>(std::lround(layout.marker_size * pixels_per_metre));
  FISHMOCAP_CHECK(marker_pixels >= 24) << "markers of " << layout.marker_size << " m are too small at " << dpi << " dpi";
  const int page_width = static_cast<int>(std::lround(0.210 * pixels_per_metre));
  const int page_height = static_cast<int>(std::lround(0.297 * pixels_per_metre));
  const int cell = marker_pixels * 2;  // marker, white border for cutting, and the label
  const int margin = static_cast<int>(std::lround(0.01 * pixels_per_metre));
  const int columns = std::max(1, (page_width - 2 * margin) / cell);
  const int rows_per_page = std::max(1, (page_height - 2 * margin) / cell);
  const int per_page = columns * rows_per_page;
  const int num_markers = static_cast<int>(layout.markers.size());
  const int pages = std::max(1, (num_markers + per_page - 1) / per_page);
  Image8 sheet(page_width * pages, page_height, 1, 255);
  for (int i = 0; i < num_markers; ++i) {
    const int page = i / per_page, slot = i % per_page;
    const int x0 = page * page_width + margin + (slot % columns) * cell + marker_pixels / 2;
    const int y0 = margin + (slot / columns) * cell + marker_pixels / 4;
    const Image8 marker = DrawMarker(layout.dictionary, layout.markers[i].id, marker_pixels);
    for (int y = 0; y < marker_pixels; ++y) {
      for (int x = 0; x < marker_pixels; ++x) sheet.At(x0 + x, y0 + y) = marker.At(x, y);
    }
    std::ostringstream label;
    label << "id " << layout.markers[i].id << "  " << layout.marker_size * 1000 << " mm";
    DrawText(label.str(), Eigen::Vector2d(x0, y0 + marker_pixels + marker_pixels / 5.0), {0, 0, 0}, marker_pixels / 6.0,
             &sheet);
  }
  return sheet;
}

}  // namespace fishmocap
