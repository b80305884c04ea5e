// An individual fish's shape as a smooth deformation of a template model:
// its body's height and width profiles along the spine, and the extent of
// each fin group (track --estimate-shape; docs/model.md, "The individual's
// shape"). The size is the rig's scale, not part of the shape.
//
// The body is the model's largest mesh group (most triangles); every other
// group is a fin group. Along the body frame's x axis the body has, at each
// x, a cross-section whose centre c(x) (the middle of the body's y and z
// extents there, from its vertices in bins along x) stays put:
//   - height factor h(u), width factor w(u): a vertex p at body fraction u
//     moves to (x, c_y + w(u) (p_y − c_y), c_z + h(u) (p_z − c_z)); u runs
//     from 0 at the snout to 1 at the body's rear end, and h, w interpolate
//     the station factors linearly (constant beyond the first and last
//     stations);
//   - fin factor f_g of fin group g: each connected shell of the group
//     moves with its base (the mean of the tenth of its vertices nearest the
//     body's axis, the line of the section centres), deformed as the body
//     there, and is scaled by f_g about it; so a fin stays on the body and
//     keeps its own shape.
// The identity shape (every factor 1) leaves the model unchanged. Topology,
// skeleton and skin weights are kept; normals are recomputed.
#pragma once

#include <string>
#include <vector>

#include "fishmocap/model/fish_model.h"

namespace fishmocap {

// Stations of the height and width profiles, fractions of the body's length
// from the snout.
inline constexpr int kShapeStations = 5;
inline constexpr double kShapeStationFractions[kShapeStations] = {0.1, 0.3, 0.5, 0.7, 0.9};

struct FishShape {
  std::vector<double> height = std::vector<double>(kShapeStations, 1.0);  // factors at the stations, > 0
  std::vector<double> width = std::vector<double>(kShapeStations, 1.0);   // factors at the stations, > 0
  std::vector<std::string> fin_groups;                                    // names, in the model's group order
  std::vector<double> fins;                                               // factor of each of fin_groups, > 0

  // The identity shape of a model: its fin groups, every factor 1.
  static FishShape Identity(const FishModel& model);
  // Number of factors: 2 kShapeStations + fin groups.
  int NumFactors() const { return 2 * kShapeStations + int(fins.size()); }
  // All factors in one vector (height, width, fins) and back.
  std::vector<double> Factors() const;
  void SetFactors(const std::vector<double>& factors);
  // Name of factor i: "height_0" … "width_4", then "fin:<group>".
  std::string FactorName(int i) const;
  // Throws fishmocap::Error naming the field for a wrong count or a factor
  // that is not positive and finite.
  void Check() const;
};

// The body group of a model: the index of its largest group (most
// triangles). Throws fishmocap::Error for a model without groups.
int BodyGroup(const FishModel& model);

// The template deformed by the shape (see the top of this file). The shape's
// fin groups must be the model's (FishShape::Identity's). Throws
// fishmocap::Error for an invalid shape.
FishModel ApplyShape(const FishModel& model, const FishShape& shape);

// The body's height and width at the stations (metres): the z and y extent
// of the body vertices within ±2.5 % of the body's length of each station.
// A deformed model's profile over its template's gives the factors of the
// deformation.
struct BodyProfile {
  std::vector<double> height, width;
};
BodyProfile MeasureBodyProfile(const FishModel& model);

// A fin group's extent: the largest distance between two vertices of one of
// its shells (metres); a fin factor scales it by the factor.
double FinExtent(const FishModel& model, const std::string& group);

}  // namespace fishmocap
