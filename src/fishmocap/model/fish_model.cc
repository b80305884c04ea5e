#include "fishmocap/model/fish_model.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include <Eigen/Geometry>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Parses "+x" / "-Z" into a signed unit vector; throws on anything else.
Eigen::Vector3d ParseAxis(const std::string& text, const char* what) {
  if (text.size() == 2 && (text[0] == '+' || text[0] == '-')) {
    const char letter = static_cast<char>(std::tolower(static_cast<unsigned char>(text[1])));
    if (letter >= 'x' && letter <= 'z') {
      Eigen::Vector3d axis = Eigen::Vector3d::Zero();
      axis[letter - 'x'] = text[0] == '+' ? 1.0 : -1.0;
      return axis;
    }
  }
  FISHMOCAP_THROW("invalid " << what << " axis '" << text
                             << "': expected one of +x, -x, +y, -y, +z, -z");
}

bool AllFinite(const Eigen::Matrix4d& matrix) { return matrix.allFinite(); }

}  // namespace

void AxisConvention::Check() const {
  const Eigen::Vector3d forward_axis = ParseAxis(forward, "forward");
  const Eigen::Vector3d up_axis = ParseAxis(up, "up");
  if (std::abs(forward_axis.dot(up_axis)) > 0.5) {
    FISHMOCAP_THROW("invalid axis convention: forward " << forward << " and up " << up
                                                        << " must be different axes");
  }
}

Eigen::Matrix3d AxisConvention::BodyFromFile() const {
  Check();
  const Eigen::Vector3d forward_axis = ParseAxis(forward, "forward");
  const Eigen::Vector3d up_axis = ParseAxis(up, "up");
  Eigen::Matrix3d body_from_file;
  body_from_file.row(0) = forward_axis.transpose();
  body_from_file.row(1) = up_axis.cross(forward_axis).transpose();
  body_from_file.row(2) = up_axis.transpose();
  return body_from_file;
}

std::string AxisConvention::ToString() const { return "forward " + forward + ", up " + up; }

void FishModel::Check() const {
  FISHMOCAP_CHECK(!joints.empty()) << "model '" << name << "' has no joints";
  std::set<std::string> names;
  for (size_t j = 0; j < joints.size(); ++j) {
    const Joint& joint = joints[j];
    FISHMOCAP_CHECK(names.insert(joint.name).second)
        << "model '" << name << "': duplicate joint name '" << joint.name << "'";
    FISHMOCAP_CHECK(j == 0 ? joint.parent == -1 : joint.parent >= 0 && joint.parent < int(j))
        << "model '" << name << "': joint " << j << " ('" << joint.name << "') has parent "
        << joint.parent << "; joints must be topologically ordered with one root first";
    FISHMOCAP_CHECK(AllFinite(joint.rest_local) && AllFinite(joint.inverse_bind))
        << "model '" << name << "': joint '" << joint.name << "' has non-finite matrices";
  }
  for (size_t v = 0; v < vertices.size(); ++v) {
    const Vertex& vertex = vertices[v];
    FISHMOCAP_CHECK(vertex.position.allFinite() && vertex.normal.allFinite())
        << "model '" << name << "': vertex " << v << " is not finite";
    double sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      FISHMOCAP_CHECK(vertex.joints[i] >= 0 && vertex.joints[i] < int(joints.size()))
          << "model '" << name << "': vertex " << v << " uses joint " << vertex.joints[i];
      FISHMOCAP_CHECK(vertex.weights[i] >= 0.0)
          << "model '" << name << "': vertex " << v << " has a negative weight";
      sum += vertex.weights[i];
    }
    FISHMOCAP_CHECK(std::abs(sum - 1.0) <= 1e-6)
        << "model '" << name << "': weights of vertex " << v << " sum to " << sum;
  }
  for (const MeshGroup& group : groups) {
    for (const Eigen::Vector3i& triangle : group.triangles) {
      for (int i = 0; i < 3; ++i) {
        FISHMOCAP_CHECK(triangle[i] >= 0 && triangle[i] < int(vertices.size()))
            << "model '" << name << "': group '" << group.name << "' uses vertex "
            << triangle[i] << " of " << vertices.size();
      }
    }
  }
}

int FishModel::FindJoint(const std::string& joint_name) const {
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == joint_name) return int(j);
  }
  return -1;
}

int FishModel::FindGroup(const std::string& group_name) const {
  for (size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].name == group_name) return int(g);
  }
  return -1;
}

int FishModel::NumTriangles() const {
  int count = 0;
  for (const MeshGroup& group : groups) count += int(group.triangles.size());
  return count;
}

std::vector<Eigen::Matrix4d> FishModel::RestWorldFromJoint() const {
  std::vector<Eigen::Matrix4d> world(joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    world[j] = joints[j].parent < 0 ? joints[j].rest_local
                                    : Eigen::Matrix4d(world[joints[j].parent] * joints[j].rest_local);
  }
  return world;
}

std::array<Eigen::Vector3d, 2> FishModel::Bounds() const {
  std::array<Eigen::Vector3d, 2> bounds = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  bool first = true;
  for (const MeshGroup& group : groups) {
    for (const Eigen::Vector3i& triangle : group.triangles) {
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d& p = vertices[triangle[i]].position;
        bounds[0] = first ? p : Eigen::Vector3d(bounds[0].cwiseMin(p));
        bounds[1] = first ? p : Eigen::Vector3d(bounds[1].cwiseMax(p));
        first = false;
      }
    }
  }
  return bounds;
}

double FishLength(const std::vector<Eigen::Vector3d>& rest_positions) {
  if (rest_positions.empty()) return 0.0;
  double low = rest_positions[0].x(), high = rest_positions[0].x();
  for (const Eigen::Vector3d& p : rest_positions) {
    low = std::min(low, p.x());
    high = std::max(high, p.x());
  }
  return high - low;
}

double FishLength(const FishModel& model) {
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(model.vertices.size());
  for (const Vertex& vertex : model.vertices) positions.push_back(vertex.position);
  return FishLength(positions);
}

MeshTopology AnalyseTopology(const std::vector<Eigen::Vector3i>& triangles) {
  // Directed edge (a, b) -> number of uses.
  std::map<std::pair<int, int>, int> directed;
  for (const Eigen::Vector3i& triangle : triangles) {
    for (int i = 0; i < 3; ++i) ++directed[{triangle[i], triangle[(i + 1) % 3]}];
  }
  MeshTopology topology;
  for (const auto& [edge, count] : directed) {
    const auto reverse = directed.find({edge.second, edge.first});
    const int reverse_count = reverse == directed.end() ? 0 : reverse->second;
    // Count each undirected edge once, from its smaller-first direction or
    // from the only direction present.
    if (edge.first > edge.second && reverse_count > 0) continue;
    const int uses = count + reverse_count;
    if (uses == 1) {
      ++topology.boundary_edges;
    } else if (uses > 2) {
      ++topology.non_manifold_edges;
    } else if (count != 1) {
      ++topology.inconsistent_edges;
    }
  }
  return topology;
}

double SignedVolume(const std::vector<Vertex>& vertices,
                    const std::vector<Eigen::Vector3i>& triangles) {
  double six_volume = 0.0;
  for (const Eigen::Vector3i& triangle : triangles) {
    six_volume += vertices[triangle[0]].position.dot(
        vertices[triangle[1]].position.cross(vertices[triangle[2]].position));
  }
  return six_volume / 6.0;
}

void ComputeVertexNormals(FishModel* model) {
  std::vector<Eigen::Vector3d> sums(model->vertices.size(), Eigen::Vector3d::Zero());
  std::vector<bool> used(model->vertices.size(), false);
  for (const MeshGroup& group : model->groups) {
    for (const Eigen::Vector3i& triangle : group.triangles) {
      const Eigen::Vector3d& a = model->vertices[triangle[0]].position;
      const Eigen::Vector3d& b = model->vertices[triangle[1]].position;
      const Eigen::Vector3d& c = model->vertices[triangle[2]].position;
      const Eigen::Vector3d area_normal = (b - a).cross(c - a);  // twice the area
      for (int i = 0; i < 3; ++i) {
        sums[triangle[i]] += area_normal;
        used[triangle[i]] = true;
      }
    }
  }
  for (size_t v = 0; v < sums.size(); ++v) {
    if (!used[v]) continue;
    const double norm = sums[v].norm();
    model->vertices[v].normal = norm > 0.0 ? Eigen::Vector3d(sums[v] / norm) : Eigen::Vector3d::UnitZ();
  }
}

void ScaleModel(double factor, FishModel* model) {
  FISHMOCAP_CHECK(factor > 0 && std::isfinite(factor)) << "scale factor must be positive";
  for (Vertex& vertex : model->vertices) vertex.position *= factor;
  for (Joint& joint : model->joints) {
    joint.rest_local.topRightCorner<3, 1>() *= factor;
    joint.inverse_bind.topRightCorner<3, 1>() *= factor;
  }
}

}  // namespace fishmocap
