#include "fishmocap/model/fish_shape.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The body's extent along x and the centres of its cross-sections.
class BodyAxis {
 public:
  explicit BodyAxis(const FishModel& model) {
    const MeshGroup& body = model.groups[size_t(BodyGroup(model))];
    std::vector<char> used(model.vertices.size(), 0);
    for (const Eigen::Vector3i& t : body.triangles) {
      for (int i = 0; i < 3; ++i) used[size_t(t[i])] = 1;
    }
    x_min_ = std::numeric_limits<double>::infinity();
    x_max_ = -x_min_;
    for (size_t v = 0; v < used.size(); ++v) {
      if (!used[v]) continue;
      x_min_ = std::min(x_min_, model.vertices[v].position.x());
      x_max_ = std::max(x_max_, model.vertices[v].position.x());
    }
    FISHMOCAP_CHECK(x_max_ > x_min_) << "model '" << model.name << "': its body group has no extent along x";
    // Bins along x: the middle of the y and z extents of the body vertices in each.
    std::vector<Eigen::Vector2d> low(kBins, Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()));
    std::vector<Eigen::Vector2d> high(kBins, -low[0]);
    for (size_t v = 0; v < used.size(); ++v) {
      if (!used[v]) continue;
      const Eigen::Vector3d& p = model.vertices[v].position;
      const int bin = Bin(p.x());
      low[size_t(bin)] = low[size_t(bin)].cwiseMin(p.tail<2>());
      high[size_t(bin)] = high[size_t(bin)].cwiseMax(p.tail<2>());
    }
    centres_.assign(kBins, Eigen::Vector2d::Zero());
    std::vector<int> filled;
    for (int b = 0; b < kBins; ++b) {
      if (low[size_t(b)].x() <= high[size_t(b)].x()) {
        centres_[size_t(b)] = 0.5 * (low[size_t(b)] + high[size_t(b)]);
        filled.push_back(b);
      }
    }
    // An empty bin takes its nearest filled neighbour's centre.
    for (int b = 0; b < kBins; ++b) {
      const int nearest = *std::min_element(filled.begin(), filled.end(),
                                            [b](int a, int c) { return std::abs(a - b) < std::abs(c - b); });
      if (nearest != b) centres_[size_t(b)] = centres_[size_t(nearest)];
    }
  }

  // Body fraction from the snout, clamped to [0, 1].
  double Fraction(double x) const { return std::clamp((x_max_ - x) / (x_max_ - x_min_), 0.0, 1.0); }
  // The section centre (y, z) at x (clamped to the body's extent), linear between bin middles.
  Eigen::Vector2d Centre(double x) const {
    const double t = std::clamp((x - x_min_) / (x_max_ - x_min_) * kBins - 0.5, 0.0, kBins - 1.0);
    const int i = std::min(int(t), kBins - 2);
    return (1.0 - (t - i)) * centres_[size_t(i)] + (t - i) * centres_[size_t(i + 1)];
  }
  // Distance of a point from the axis: the line of the section centres over
  // the body's extent.
  double DistanceFromAxis(const Eigen::Vector3d& p) const {
    const double outside = std::max({0.0, x_min_ - p.x(), p.x() - x_max_});
    return std::hypot(outside, (p.tail<2>() - Centre(p.x())).norm());
  }
  double length() const { return x_max_ - x_min_; }

 private:
  static constexpr int kBins = 40;
  int Bin(double x) const { return std::clamp(int((x - x_min_) / (x_max_ - x_min_) * kBins), 0, kBins - 1); }
  double x_min_ = 0.0, x_max_ = 0.0;
  std::vector<Eigen::Vector2d> centres_;
};

// A station profile's factor at body fraction u: linear between stations,
// constant beyond the first and the last.
double ProfileFactor(const std::vector<double>& factors, double u) {
  if (u <= kShapeStationFractions[0]) return factors.front();
  for (int s = 1; s < kShapeStations; ++s) {
    if (u <= kShapeStationFractions[s]) {
      const double t =
          (u - kShapeStationFractions[s - 1]) / (kShapeStationFractions[s] - kShapeStationFractions[s - 1]);
      return (1.0 - t) * factors[size_t(s - 1)] + t * factors[size_t(s)];
    }
  }
  return factors.back();
}

// The connected shells of a group (vertex sets joined by its triangles).
std::vector<std::vector<int>> Shells(const MeshGroup& group, size_t num_vertices) {
  std::vector<int> parent(num_vertices);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int v) {
    while (parent[size_t(v)] != v) v = parent[size_t(v)] = parent[size_t(parent[size_t(v)])];
    return v;
  };
  std::vector<char> used(num_vertices, 0);
  for (const Eigen::Vector3i& t : group.triangles) {
    for (int i = 0; i < 3; ++i) {
      used[size_t(t[i])] = 1;
      parent[size_t(find(t[i]))] = find(t[(i + 1) % 3]);
    }
  }
  std::vector<int> shell_of(num_vertices, -1);
  std::vector<std::vector<int>> shells;
  for (size_t v = 0; v < num_vertices; ++v) {
    if (!used[v]) continue;
    const int root = find(int(v));
    if (shell_of[size_t(root)] < 0) {
      shell_of[size_t(root)] = int(shells.size());
      shells.emplace_back();
    }
    shells[size_t(shell_of[size_t(root)])].push_back(int(v));
  }
  return shells;
}

// A shell's base: the mean of the tenth of its vertices (at least one)
// nearest the body's axis.
Eigen::Vector3d ShellBase(const FishModel& model, const BodyAxis& axis, std::vector<int> shell) {
  const size_t count = std::max<size_t>(1, shell.size() / 10);
  std::nth_element(shell.begin(), shell.begin() + long(count - 1), shell.end(), [&](int a, int b) {
    return axis.DistanceFromAxis(model.vertices[size_t(a)].position) <
           axis.DistanceFromAxis(model.vertices[size_t(b)].position);
  });
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < count; ++i) base += model.vertices[size_t(shell[i])].position / double(count);
  return base;
}

}  // namespace

FishShape FishShape::Identity(const FishModel& model) {
  FishShape shape;
  const int body = BodyGroup(model);
  for (size_t g = 0; g < model.groups.size(); ++g) {
    if (int(g) == body) continue;
    shape.fin_groups.push_back(model.groups[g].name);
    shape.fins.push_back(1.0);
  }
  return shape;
}

std::vector<double> FishShape::Factors() const {
  std::vector<double> factors = height;
  factors.insert(factors.end(), width.begin(), width.end());
  factors.insert(factors.end(), fins.begin(), fins.end());
  return factors;
}

void FishShape::SetFactors(const std::vector<double>& factors) {
  FISHMOCAP_CHECK_EQ(int(factors.size()), NumFactors()) << "shape factors";
  height.assign(factors.begin(), factors.begin() + kShapeStations);
  width.assign(factors.begin() + kShapeStations, factors.begin() + 2 * kShapeStations);
  fins.assign(factors.begin() + 2 * kShapeStations, factors.end());
}

std::string FishShape::FactorName(int i) const {
  if (i < kShapeStations) return "height_" + std::to_string(i);
  if (i < 2 * kShapeStations) return "width_" + std::to_string(i - kShapeStations);
  return "fin:" + fin_groups[size_t(i - 2 * kShapeStations)];
}

void FishShape::Check() const {
  FISHMOCAP_CHECK(int(height.size()) == kShapeStations && int(width.size()) == kShapeStations)
      << "shape: height and width need " << kShapeStations << " station factors each";
  FISHMOCAP_CHECK(fins.size() == fin_groups.size()) << "shape: one fin factor per fin group";
  const std::vector<double> factors = Factors();
  for (int i = 0; i < NumFactors(); ++i) {
    FISHMOCAP_REQUIRE(std::isfinite(factors[size_t(i)]) && factors[size_t(i)] > 0.0)
        << "shape: factor " << FactorName(i) << " = " << factors[size_t(i)] << " must be > 0";
  }
}

int BodyGroup(const FishModel& model) {
  FISHMOCAP_CHECK(!model.groups.empty()) << "model '" << model.name << "' has no mesh groups";
  int body = 0;
  for (size_t g = 1; g < model.groups.size(); ++g) {
    if (model.groups[g].triangles.size() > model.groups[size_t(body)].triangles.size()) body = int(g);
  }
  return body;
}

FishModel ApplyShape(const FishModel& model, const FishShape& shape) {
  shape.Check();
  const FishShape identity = FishShape::Identity(model);
  FISHMOCAP_CHECK(shape.fin_groups == identity.fin_groups)
      << "shape: its fin groups are not those of model '" << model.name << "'";
  const BodyAxis axis(model);
  auto deform = [&](const Eigen::Vector3d& p) {
    const double u = axis.Fraction(p.x());
    const Eigen::Vector2d centre = axis.Centre(p.x());
    return Eigen::Vector3d(p.x(), centre.x() + ProfileFactor(shape.width, u) * (p.y() - centre.x()),
                           centre.y() + ProfileFactor(shape.height, u) * (p.z() - centre.y()));
  };
  FishModel shaped = model;
  for (Vertex& vertex : shaped.vertices) vertex.position = deform(vertex.position);
  // Each fin shell keeps its own shape: it moves with its base on the body
  // and is scaled about it.
  for (size_t f = 0; f < shape.fin_groups.size(); ++f) {
    const MeshGroup& group = model.groups[size_t(model.FindGroup(shape.fin_groups[f]))];
    for (const std::vector<int>& shell : Shells(group, model.vertices.size())) {
      const Eigen::Vector3d base = ShellBase(model, axis, shell), moved = deform(base);
      for (int v : shell) {
        shaped.vertices[size_t(v)].position = moved + shape.fins[f] * (model.vertices[size_t(v)].position - base);
      }
    }
  }
  ComputeVertexNormals(&shaped);
  return shaped;
}

BodyProfile MeasureBodyProfile(const FishModel& model) {
  constexpr double kProfileWindow = 0.025;  // of the body's length, either side of a station
  const BodyAxis axis(model);
  const MeshGroup& body = model.groups[size_t(BodyGroup(model))];
  BodyProfile profile;
  for (int s = 0; s < kShapeStations; ++s) {
    double z_low = std::numeric_limits<double>::infinity(), z_high = -z_low, y_low = z_low, y_high = -z_low;
    for (const Eigen::Vector3i& t : body.triangles) {
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d& p = model.vertices[size_t(t[i])].position;
        if (std::abs(axis.Fraction(p.x()) - kShapeStationFractions[s]) > kProfileWindow) continue;
        z_low = std::min(z_low, p.z());
        z_high = std::max(z_high, p.z());
        y_low = std::min(y_low, p.y());
        y_high = std::max(y_high, p.y());
      }
    }
    profile.height.push_back(z_high - z_low);
    profile.width.push_back(y_high - y_low);
  }
  return profile;
}

double FinExtent(const FishModel& model, const std::string& group_name) {
  const int g = model.FindGroup(group_name);
  FISHMOCAP_CHECK(g >= 0) << "model '" << model.name << "' has no group '" << group_name << "'";
  double extent = 0.0;
  for (const std::vector<int>& shell : Shells(model.groups[size_t(g)], model.vertices.size())) {
    for (size_t i = 0; i < shell.size(); ++i) {
      for (size_t j = i + 1; j < shell.size(); ++j) {
        const double d = (model.vertices[size_t(shell[i])].position - model.vertices[size_t(shell[j])].position).norm();
        extent = std::max(extent, d);
      }
    }
  }
  return extent;
}

}  // namespace fishmocap
