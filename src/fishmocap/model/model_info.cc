#include "fishmocap/model/model_info.h"

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <set>
#include <sstream>

#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/species.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

FishModel LoadModel(const std::string& model, const GltfReadOptions& options) {
  if (IsBuiltInSpecies(model)) return MakeSpeciesModel(model);
  std::error_code error;
  if (!std::filesystem::exists(model, error)) {
    std::string known;
    for (const SpeciesInfo& species : BuiltInSpecies()) known += (known.empty() ? "" : ", ") + species.name;
    FISHMOCAP_THROW(model << ": no such model file and no such built-in species (" << known << ")");
  }
  return ReadGltf(model, options);
}

std::string ModelInfo(const FishModel& model) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out << "model: " << model.name << "\n";
  out << "source axes: " << model.source_axes
      << " (stored in the body frame: +x forward, +y left, +z up, origin at the root joint)\n";

  const std::vector<Eigen::Matrix4d> rest_world = model.RestWorldFromJoint();
  out << "joints (" << model.joints.size() << "), rest position in mm:\n";
  std::function<void(int, int)> print = [&](int joint, int depth) {
    const Eigen::Vector3d position = rest_world[joint].topRightCorner<3, 1>() * 1e3;
    out << "  " << std::string(2 * depth, ' ') << model.joints[joint].name;
    out.precision(2);
    out << "  (" << position.x() << ", " << position.y() << ", " << position.z() << ")\n";
    for (size_t child = 0; child < model.joints.size(); ++child) {
      if (model.joints[child].parent == joint) print(int(child), depth + 1);
    }
  };
  print(0, 0);

  out << "mesh groups (" << model.groups.size() << "):\n";
  for (const MeshGroup& group : model.groups) {
    std::set<int> used;
    for (const Eigen::Vector3i& triangle : group.triangles) used.insert(triangle.data(), triangle.data() + 3);
    const MeshTopology topology = AnalyseTopology(group.triangles);
    out << "  " << group.name << ": " << used.size() << " vertices, " << group.triangles.size() << " triangles, "
        << (group.enabled ? "enabled" : "disabled") << ", " << (topology.IsClosed() ? "closed" : "not closed") << "\n";
  }
  out << "vertices: " << model.vertices.size() << "\n";
  out << "triangles: " << model.NumTriangles() << "\n";
  const std::array<Eigen::Vector3d, 2> bounds = model.Bounds();
  const Eigen::Vector3d size = bounds[1] - bounds[0];
  out.precision(4);
  out << "size: length " << FishLength(model) << " m, width " << size.y() << " m, height " << size.z() << " m\n";
  out << "bounds: x [" << bounds[0].x() << ", " << bounds[1].x() << "], y [" << bounds[0].y() << ", " << bounds[1].y()
      << "], z [" << bounds[0].z() << ", " << bounds[1].z() << "] m\n";
  // The shape's measures (fish_shape.h): an individual's over its template's
  // are the factors of its shape.
  const BodyProfile profile = MeasureBodyProfile(model);
  out << "body profile at";
  for (double station : kShapeStationFractions) out << " " << station;
  out << " of its length: height (mm)";
  for (double height : profile.height) out << " " << 1e3 * height;
  out << ", width (mm)";
  for (double width : profile.width) out << " " << 1e3 * width;
  out << "\nfin extents (mm):";
  for (const std::string& fin : FishShape::Identity(model).fin_groups)
    out << " " << fin << " " << 1e3 * FinExtent(model, fin);
  out << "\n";
  return out.str();
}

}  // namespace fishmocap
