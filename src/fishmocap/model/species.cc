#include "fishmocap/model/species.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Body stations, as fractions of the body length (snout to the end of the
// caudal peduncle), at which the table gives the body profile.
constexpr int kNumStations = 8;
constexpr std::array<double, kNumStations> kStations = {0.0, 0.03, 0.10, 0.25, 0.45, 0.65, 0.85, 1.0};

constexpr int kNumSpineJoints = 4;
constexpr int kNumCaudalJoints = 3;
constexpr int kBodyRings = 42;     // cross-sections between snout and tail cap
constexpr int kBodySegments = 20;  // vertices around a cross-section

// A median fin (dorsal or anal) on the body's top or bottom. Lengths are
// fractions of the total length; positions are distances from the snout.
struct MedianFinShape {
  double start;         // front end of the base
  double end;           // rear end of the base
  double front_height;  // height of the front ray above the body outline
  double rear_height;   // height of the rear ray
  double sweep;         // backward lean of the rays at the fin's edge
  double round;         // outward bulge of the fin's edge at its middle
  int columns;          // grid size along the base (>= 3)
  int rows;             // grid size from base to edge (>= 3)
};

// The caudal fin behind the peduncle.
struct CaudalFinShape {
  double length;  // from the peduncle end to the tips of the lobes
  double spread;  // half-height at the tips
  double fork;    // > 0 forked (middle shorter by fork × length), < 0 rounded
  int columns;
  int rows;
};

// The pectoral fins, one on each side behind the head.
struct PectoralFinShape {
  double position;  // distance of the base from the snout
  double length;    // ray length
  double base;      // base length
  double out;       // angle away from the body side, radians
  double down;      // downward angle, radians
};

// All shape data of one species: the ONE table below holds every number.
struct SpeciesShape {
  const char* name;
  const char* scientific_name;
  const char* description;
  double length;                                 // total length, metres
  double body_end;                               // end of the caudal peduncle, fraction of the length
  double head_joint;                             // position of the root joint "head", fraction of the length
  double thickness;                              // maximum fin thickness, fraction of the length
  std::array<double, kNumStations> half_height;  // body half-height at the stations
  std::array<double, kNumStations> half_width;   // body half-width
  std::array<double, kNumStations> centre;       // height of the section centre (z)
  MedianFinShape dorsal;
  MedianFinShape anal;
  CaudalFinShape caudal;
  PectoralFinShape pectoral;
};

const SpeciesShape kSpecies[] = {
    {"sailfin_molly_female",
     "Poecilia latipinna",
     "female: deep belly, small rounded dorsal fin",
     0.050,
     0.80,
     0.22,
     0.006,
     {0.0, 0.030, 0.070, 0.105, 0.115, 0.090, 0.060, 0.050},
     {0.0, 0.022, 0.042, 0.058, 0.055, 0.040, 0.024, 0.016},
     {0.0, -0.004, -0.008, -0.012, -0.012, -0.006, 0.0, 0.0},
     {0.40, 0.58, 0.085, 0.060, 0.040, 0.015, 8, 4},
     {0.52, 0.64, 0.070, 0.045, 0.035, 0.010, 6, 4},
     {0.21, 0.080, -0.15, 8, 6},
     {0.25, 0.085, 0.030, 0.55, 0.35}},
    {"sailfin_molly_male",
     "Poecilia latipinna",
     "male: slimmer body, large dorsal sail",
     0.050,
     0.80,
     0.22,
     0.006,
     {0.0, 0.028, 0.062, 0.092, 0.098, 0.080, 0.058, 0.050},
     {0.0, 0.020, 0.038, 0.052, 0.050, 0.037, 0.022, 0.015},
     {0.0, -0.002, -0.004, -0.006, -0.006, -0.003, 0.0, 0.0},
     {0.25, 0.68, 0.130, 0.210, 0.060, 0.040, 14, 5},
     {0.50, 0.60, 0.060, 0.040, 0.030, 0.010, 6, 4},
     {0.21, 0.090, -0.20, 8, 6},
     {0.25, 0.085, 0.030, 0.55, 0.35}},
    {"guppy",
     "Poecilia reticulata",
     "female: rounded body, broad rounded caudal fin",
     0.035,
     0.76,
     0.22,
     0.007,
     {0.0, 0.028, 0.060, 0.095, 0.105, 0.080, 0.050, 0.042},
     {0.0, 0.022, 0.040, 0.055, 0.052, 0.038, 0.022, 0.015},
     {0.0, -0.004, -0.008, -0.010, -0.010, -0.004, 0.0, 0.0},
     {0.48, 0.62, 0.080, 0.060, 0.045, 0.015, 8, 4},
     {0.54, 0.64, 0.060, 0.040, 0.035, 0.010, 6, 4},
     {0.25, 0.110, -0.25, 8, 6},
     {0.24, 0.090, 0.032, 0.55, 0.35}},
    {"three_spined_stickleback",
     "Gasterosteus aculeatus",
     "fusiform body, slender peduncle, soft dorsal and anal fins, slightly forked caudal fin",
     0.050,
     0.82,
     0.24,
     0.005,
     {0.0, 0.024, 0.052, 0.082, 0.088, 0.060, 0.028, 0.020},
     {0.0, 0.020, 0.036, 0.048, 0.045, 0.030, 0.014, 0.008},
     {0.0, 0.002, 0.0, -0.004, -0.004, 0.0, 0.002, 0.002},
     {0.50, 0.74, 0.060, 0.045, 0.030, 0.010, 10, 4},
     {0.56, 0.74, 0.050, 0.040, 0.030, 0.008, 8, 4},
     {0.18, 0.070, 0.25, 8, 6},
     {0.27, 0.095, 0.035, 0.60, 0.30}},
    // Adult zebrafish: 25 to 35 mm long, fusiform and laterally compressed,
    // dorsal fin above the longer-based anal fin behind mid-body, forked
    // caudal fin (Spence et al. 2008, "The behaviour and ecology of the
    // zebrafish, Danio rerio", Biological Reviews 83(1); the adult stages of
    // Parichy et al. 2009, "Normal table of postembryonic zebrafish
    // development", Developmental Dynamics 238(12)): body depth about a fifth
    // of the standard length (0.16 of the total), the caudal fin about a fifth
    // of the total length, the peduncle about half the body's depth.
    {"zebrafish",
     "Danio rerio",
     "adult: slender, laterally compressed body, forked caudal fin",
     0.035,
     0.80,
     0.22,
     0.005,
     {0.0, 0.022, 0.048, 0.072, 0.080, 0.066, 0.045, 0.038},
     {0.0, 0.018, 0.032, 0.044, 0.042, 0.030, 0.017, 0.011},
     {0.0, 0.002, 0.0, -0.004, -0.004, -0.002, 0.0, 0.0},
     {0.47, 0.58, 0.070, 0.040, 0.030, 0.010, 8, 4},
     {0.50, 0.66, 0.065, 0.030, 0.030, 0.008, 10, 4},
     {0.20, 0.100, 0.35, 8, 6},
     {0.22, 0.080, 0.025, 0.55, 0.35}},
};

const SpeciesShape& FindShape(const std::string& name) {
  for (const SpeciesShape& shape : kSpecies) {
    if (name == shape.name) return shape;
  }
  std::string known;
  for (const SpeciesShape& shape : kSpecies) known += std::string(known.empty() ? "" : ", ") + shape.name;
  FISHMOCAP_THROW("unknown species '" << name << "' (built-in species: " << known << ")");
}

// Catmull-Rom interpolation of the station values at body fraction u ∈ [0, 1].
double Profile(const std::array<double, kNumStations>& values, double u) {
  u = std::clamp(u, 0.0, 1.0);
  int i = 0;
  while (i < kNumStations - 2 && u > kStations[i + 1]) ++i;
  const double t = (u - kStations[i]) / (kStations[i + 1] - kStations[i]);
  auto slope = [&](int k) {
    const int lo = std::max(k - 1, 0);
    const int hi = std::min(k + 1, kNumStations - 1);
    return (values[hi] - values[lo]) / (kStations[hi] - kStations[lo]) * (kStations[i + 1] - kStations[i]);
  };
  const double t2 = t * t;
  const double t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * values[i] + (t3 - 2 * t2 + t) * slope(i) + (-2 * t3 + 3 * t2) * values[i + 1] +
         (t3 - t2) * slope(i + 1);
}

// Builds the model in the body frame in units of the total length (scaled to
// metres at the end). Along the length, shapes are given by d, the distance
// behind the snout; Body() maps it to body coordinates.
class Builder {
 public:
  explicit Builder(const SpeciesShape& shape) : shape_(shape) {}

  // Body outline at distance d behind the snout (fractions of the length).
  double HalfHeight(double d) const { return std::max(Profile(shape_.half_height, d / shape_.body_end), 0.0); }
  double HalfWidth(double d) const { return std::max(Profile(shape_.half_width, d / shape_.body_end), 0.0); }
  double Centre(double d) const { return Profile(shape_.centre, d / shape_.body_end); }

  // The body-frame point at distance d behind the snout, in units of the length.
  Eigen::Vector3d Body(double d, double y, double z) const { return {shape_.head_joint - d, y, z}; }

  int AddVertex(const Eigen::Vector3d& position) {
    Vertex vertex;
    vertex.position = position;
    model_.vertices.push_back(vertex);
    return int(model_.vertices.size()) - 1;
  }

  void AddBody() {
    MeshGroup group;
    group.name = "body";
    const int snout = AddVertex(Body(0.0, 0.0, Centre(0.0)));
    std::vector<int> previous(kBodySegments, snout);
    for (int r = 1; r <= kBodyRings; ++r) {
      // Rings cluster towards the rounded snout: u = (r / R)^1.5.
      const double d = shape_.body_end * std::pow(double(r) / kBodyRings, 1.5);
      std::vector<int> ring;
      for (int s = 0; s < kBodySegments; ++s) {
        const double angle = 2.0 * kPi * s / kBodySegments;
        ring.push_back(AddVertex(Body(d, HalfWidth(d) * std::cos(angle), Centre(d) + HalfHeight(d) * std::sin(angle))));
      }
      for (int s = 0; s < kBodySegments; ++s) {
        const int next = (s + 1) % kBodySegments;
        if (r == 1) {
          group.triangles.emplace_back(snout, ring[s], ring[next]);
        } else {
          group.triangles.emplace_back(previous[s], ring[s], ring[next]);
          group.triangles.emplace_back(previous[s], ring[next], previous[next]);
        }
      }
      previous = ring;
    }
    const double end = shape_.body_end;
    const int tail = AddVertex(Body(end + 0.3 * HalfWidth(end), 0.0, Centre(end)));
    for (int s = 0; s < kBodySegments; ++s) {
      group.triangles.emplace_back(previous[s], tail, previous[(s + 1) % kBodySegments]);
    }
    model_.groups.push_back(std::move(group));
  }

  // A thin closed shell over the grid points[a][b] (a along the base, b from
  // the base to the edge): two sides offset by ± thickness / 2 along the grid
  // normal, sharing the rim vertices. The side the normal points to is wound
  // counter-clockwise seen from outside.
  void AddFinShell(const std::vector<std::vector<Eigen::Vector3d>>& points, MeshGroup* group) {
    const int columns = int(points.size());
    const int rows = int(points[0].size());
    auto interior = [&](int a, int b) { return a > 0 && a < columns - 1 && b > 0 && b < rows - 1; };
    std::vector<std::vector<std::array<int, 2>>> index(columns, std::vector<std::array<int, 2>>(rows));
    for (int a = 0; a < columns; ++a) {
      for (int b = 0; b < rows; ++b) {
        if (!interior(a, b)) {
          index[a][b][0] = index[a][b][1] = AddVertex(points[a][b]);
          continue;
        }
        const Eigen::Vector3d along = points[a + 1][b] - points[a - 1][b];
        const Eigen::Vector3d out = points[a][b + 1] - points[a][b - 1];
        const Eigen::Vector3d normal = along.cross(out).normalized();
        const double thickness =
            shape_.thickness * std::sqrt(std::sin(kPi * a / (columns - 1)) * std::sin(kPi * b / (rows - 1)));
        index[a][b][0] = AddVertex(points[a][b] + 0.5 * thickness * normal);
        index[a][b][1] = AddVertex(points[a][b] - 0.5 * thickness * normal);
      }
    }
    for (int a = 0; a + 1 < columns; ++a) {
      for (int b = 0; b + 1 < rows; ++b) {
        // Split each cell along a diagonal through an interior vertex, so that
        // no triangle lies entirely on the rim (where both sides coincide).
        const bool diagonal_ac = interior(a, b) || interior(a + 1, b + 1);
        for (int side = 0; side < 2; ++side) {
          const int pa = index[a][b][side], pb = index[a + 1][b][side];
          const int pc = index[a + 1][b + 1][side], pd = index[a][b + 1][side];
          std::array<Eigen::Vector3i, 2> cell =
              diagonal_ac ? std::array<Eigen::Vector3i, 2>{Eigen::Vector3i(pa, pb, pc), Eigen::Vector3i(pa, pc, pd)}
                          : std::array<Eigen::Vector3i, 2>{Eigen::Vector3i(pa, pb, pd), Eigen::Vector3i(pb, pc, pd)};
          for (Eigen::Vector3i triangle : cell) {
            if (side == 1) std::swap(triangle[1], triangle[2]);
            group->triangles.push_back(triangle);
          }
        }
      }
    }
  }

  // Dorsal (direction +1) or anal (direction −1) fin.
  void AddMedianFin(const MedianFinShape& fin, double direction, const char* name) {
    std::vector<std::vector<Eigen::Vector3d>> points(fin.columns, std::vector<Eigen::Vector3d>(fin.rows));
    for (int a = 0; a < fin.columns; ++a) {
      const double t = double(a) / (fin.columns - 1);
      const double d = fin.start + t * (fin.end - fin.start);
      const double outline = Centre(d) + direction * HalfHeight(d);
      const Eigen::Vector3d base = Body(d, 0.0, Centre(d) + direction * 0.7 * HalfHeight(d));
      const double height =
          fin.front_height + t * (fin.rear_height - fin.front_height) + 4.0 * t * (1.0 - t) * fin.round;
      const Eigen::Vector3d edge = Body(d + fin.sweep, 0.0, outline + direction * height);
      for (int b = 0; b < fin.rows; ++b) {
        points[a][b] = base + (edge - base) * (double(b) / (fin.rows - 1));
      }
    }
    MeshGroup group;
    group.name = name;
    AddFinShell(points, &group);
    model_.groups.push_back(std::move(group));
  }

  void AddCaudalFin() {
    const CaudalFinShape& fin = shape_.caudal;
    const double end = shape_.body_end;
    const double inset = 0.03;  // the base sits inside the peduncle
    std::vector<std::vector<Eigen::Vector3d>> points(fin.columns, std::vector<Eigen::Vector3d>(fin.rows));
    for (int a = 0; a < fin.columns; ++a) {
      const double t = double(a) / (fin.columns - 1);  // bottom to top
      const double d_base = end - inset;
      const Eigen::Vector3d base = Body(d_base, 0.0, Centre(d_base) + 0.8 * (2.0 * t - 1.0) * HalfHeight(d_base));
      const Eigen::Vector3d edge = Body(end + fin.length * (1.0 - fin.fork * 4.0 * t * (1.0 - t)), 0.0,
                                        Centre(end) + fin.spread * (2.0 * t - 1.0));
      for (int b = 0; b < fin.rows; ++b) {
        points[a][b] = base + (edge - base) * (double(b) / (fin.rows - 1));
      }
    }
    MeshGroup group;
    group.name = "caudal_fin";
    AddFinShell(points, &group);
    model_.groups.push_back(std::move(group));
  }

  void AddPectoralFins() {
    const PectoralFinShape& fin = shape_.pectoral;
    MeshGroup group;
    group.name = "pectoral_fins";
    constexpr int kColumns = 5;
    constexpr int kRows = 4;
    for (double side : {1.0, -1.0}) {  // left (+y), right (−y)
      const double d = fin.position;
      const Eigen::Vector3d ray(-std::cos(fin.out) * std::cos(fin.down), side * std::sin(fin.out) * std::cos(fin.down),
                                -std::sin(fin.down));
      std::vector<std::vector<Eigen::Vector3d>> points(kColumns, std::vector<Eigen::Vector3d>(kRows));
      for (int a = 0; a < kColumns; ++a) {
        const double t = double(a) / (kColumns - 1);  // top of the base to its bottom
        const Eigen::Vector3d base =
            Body(d + 0.3 * fin.base * t, side * 0.75 * HalfWidth(d), Centre(d) + fin.base * (0.5 - t));
        const Eigen::Vector3d edge = base + fin.length * (1.0 - 0.4 * t) * ray;
        for (int b = 0; b < kRows; ++b) points[a][b] = base + (edge - base) * (double(b) / (kRows - 1));
      }
      AddFinShell(points, &group);
    }
    model_.groups.push_back(std::move(group));
  }

  // Joints along the length, skin weights, and the scaling to metres.
  FishModel Finish() {
    std::vector<double> joint_d = {shape_.head_joint};
    std::vector<std::string> names = {"head"};
    for (int k = 1; k <= kNumSpineJoints; ++k) {
      joint_d.push_back(shape_.head_joint + (shape_.body_end - shape_.head_joint) * k / (kNumSpineJoints + 1));
      names.push_back("spine_" + std::to_string(k));
    }
    for (int k = 0; k < kNumCaudalJoints; ++k) {
      joint_d.push_back(shape_.body_end + shape_.caudal.length * k / kNumCaudalJoints);
      names.push_back("caudal_" + std::to_string(k + 1));
    }
    const double metres = shape_.length;
    for (size_t j = 0; j < joint_d.size(); ++j) {
      Joint joint;
      joint.name = names[j];
      joint.parent = int(j) - 1;
      if (j > 0) joint.rest_local(0, 3) = -(joint_d[j] - joint_d[j - 1]) * metres;
      joint.inverse_bind(0, 3) = (joint_d[j] - shape_.head_joint) * metres;
      model_.joints.push_back(joint);
    }
    for (Vertex& vertex : model_.vertices) {
      const double d = shape_.head_joint - vertex.position.x();
      const int last = int(joint_d.size()) - 1;
      int i = 0;
      while (i < last && d > joint_d[i + 1]) ++i;
      const double t = i == last ? 0.0 : std::clamp((d - joint_d[i]) / (joint_d[i + 1] - joint_d[i]), 0.0, 1.0);
      const double blend = t * t * (3.0 - 2.0 * t);
      vertex.joints = {i, std::min(i + 1, last), 0, 0};
      vertex.weights = {1.0 - blend, blend, 0.0, 0.0};
      if (blend == 0.0) vertex.joints[1] = 0;
      vertex.position *= metres;
    }
    model_.name = shape_.name;
    ComputeVertexNormals(&model_);
    model_.Check();
    return std::move(model_);
  }

 private:
  const SpeciesShape& shape_;
  FishModel model_;
};

}  // namespace

std::vector<SpeciesInfo> BuiltInSpecies() {
  std::vector<SpeciesInfo> species;
  for (const SpeciesShape& shape : kSpecies) {
    species.push_back({shape.name, shape.scientific_name, shape.description, shape.length});
  }
  return species;
}

bool IsBuiltInSpecies(const std::string& name) {
  return std::any_of(std::begin(kSpecies), std::end(kSpecies),
                     [&](const SpeciesShape& shape) { return name == shape.name; });
}

FishModel MakeSpeciesModel(const std::string& name) {
  const SpeciesShape& shape = FindShape(name);
  Builder builder(shape);
  builder.AddBody();
  builder.AddCaudalFin();
  builder.AddMedianFin(shape.dorsal, /*direction=*/1.0, "dorsal_fin");
  builder.AddMedianFin(shape.anal, /*direction=*/-1.0, "anal_fin");
  builder.AddPectoralFins();
  return builder.Finish();
}

}  // namespace fishmocap
