// The ArUco markers stuck on the tank's outer glass for the tank calibration
// (docs/calibration.md): where each marker's corners are in the world frame,
// the standard layout for a tank, and the printable sheet of the markers. The
// layout's file (fishmocap-markers/1) is io/calibration_files.h's. Lengths are
// metres in the world (tank) frame of docs/conventions.md.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// An ArUco marker stuck on the tank, its corners in the world frame in the
// order printed (top-left, top-right, bottom-right, bottom-left).
struct TankMarker {
  int id = 0;
  std::array<Eigen::Vector3d, 4> corners;
};

struct MarkerLayout {
  std::string dictionary = "DICT_4X4_50";
  double marker_size = 0.02;  // metres, side of the black square
  std::vector<TankMarker> markers;
  // The marker with this id, or nullptr.
  const TankMarker* Find(int id) const;
};

// The default layout for a tank, from its inner size and glass thickness:
// ids 0-3 at the corners of the front pane's outer face, 4-7 at the back
// pane's, 8-11 at the left wall's, 12-15 at the right wall's (each 3 mm in
// from the pane's outer edges, facing out), and 16-19 on horizontal tabs at
// the top of the tank (z = H) just left and right of the four vertical
// corners, 3 mm out, facing up. Throws fishmocap::Error when marker_size is
// not positive or two markers do not fit on the tank's smallest side.
MarkerLayout DefaultMarkerLayout(const Tank& tank, double marker_size);

// A printable sheet of the layout's markers at true size with their ids
// (gray, `dpi` pixels per inch, A4 pages side by side when they do not fit one).
// Throws fishmocap::Error when dpi is outside 72 … 1200 or the markers are
// smaller than 24 pixels at that resolution.
Image8 DrawMarkerSheet(const MarkerLayout& layout, int dpi);

}  // namespace fishmocap
