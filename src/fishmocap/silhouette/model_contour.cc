#include "fishmocap/silhouette/model_contour.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <ceres/jet.h>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A triangle that shares a vertex with a sample's own edge hides the sample
// only when the sample lies deeper inside it than the sample's distance from
// the straight line through its vertex pixels (the sag of the projected curve
// of the edge, which can carry a visible sample into a neighbouring triangle
// next to the shared vertex), and at least this deep, pixels: near-grazing
// neighbours whose side runs along the edge cover it only by rounding.
constexpr double kSharedVertexFloorPx = 1e-3;
// Bisection steps that locate where an edge passes behind another part: the
// crossing is found to 2^-6 of the sample spacing.
constexpr int kCrossingBisections = 6;
// Levels of gap probes between hidden samples: visible pieces down to 2^-3 of
// the sample spacing are found.
constexpr int kGapProbeLevels = 3;
// Forward-mode derivative lanes per skinning pass.
constexpr int kJetLanes = 4;
using Jet = ceres::Jet<double, kJetLanes>;

// A triangle of projected vertices, for the point-in-triangle test.
struct ScreenTriangle {
  Eigen::Vector2d p[3];  // pixels
  // Side k runs from p[k] to p[k+1]; normal_u[k] u + normal_v[k] v − offset[k]
  // is |side k| times the distance of a pixel (u, v) inside it (the side
  // turned inwards, not normalised).
  double normal_u[3], normal_v[3], offset[3];
  // Bounding box of p, pixels.
  Eigen::Vector2d low, high;
  // True when q is inside or on a side.
  bool Contains(const Eigen::Vector2d& q) const {
    return normal_u[0] * q.x() + normal_v[0] * q.y() >= offset[0] &&
           normal_u[1] * q.x() + normal_v[1] * q.y() >= offset[1] &&
           normal_u[2] * q.x() + normal_v[2] * q.y() >= offset[2];
  }
  // Smallest distance of q inside the three sides (negative outside), pixels.
  double Depth(const Eigen::Vector2d& q) const {
    double depth = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      depth = std::min(depth, (normal_u[k] * q.x() + normal_v[k] * q.y() - offset[k]) /
                                  std::hypot(normal_u[k], normal_v[k]));
    }
    return depth;
  }
};

// A run of consecutive kept samples along one edge.
struct Run {
  int begin, end;          // range in Buffers::samples
  int start_vertex;        // model vertex at the first sample (t = 0), or -1
  int end_vertex;          // model vertex at the last sample (t = 1), or -1
};

// A silhouette edge to sample: `steps` equal steps in the edge parameter, the
// interior ones at first_sample.. in Buffers::sample_points, and the unit
// direction of the chord between its vertex pixels.
struct SilhouetteEdge {
  int edge;
  int steps;
  int first_sample;  // in Buffers::sample_points
  // Its samples in order along the edge, Buffers::sequence[first_entry ..
  // first_entry + num_entries): the regular ones and any gap probes.
  int first_entry = 0, num_entries = 0;
  Eigen::Vector2d chord_direction;
};

// A sample of a silhouette edge: parameter, exact pixel, and whether it is
// visible; otherwise the occluder triangle that hides it, or -1 when none is
// known (no pixel, or the triangles around a vertex).
struct EdgeEntry {
  double t = 0.0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  bool visible = false;
  int occluder = -1;
};

// Two hidden samples of a silhouette edge between which a probe is taken.
struct Gap {
  int silhouette;  // in Buffers::silhouette
  EdgeEntry a, b;
};

// A sample taken between two hidden samples.
struct Probe {
  int silhouette;
  EdgeEntry entry;
};

// Where a silhouette edge passes from a visible regular sample to a hidden
// one: the bracket in the edge parameter, narrowed by bisection, and the pixel
// of its visible end.
struct Crossing {
  int silhouette;  // in Buffers::silhouette
  double t_visible, t_hidden;
  Eigen::Vector2d pixel_visible;
};

// A possible join of two free run ends.
struct EndPair {
  double distance_squared;
  int end_0, end_1;
  bool operator<(const EndPair& other) const {
    if (distance_squared != other.distance_squared) return distance_squared < other.distance_squared;
    if (end_0 != other.end_0) return end_0 < other.end_0;
    return end_1 < other.end_1;
  }
};

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Unit direction, at a point in the water, of the light path towards the
// camera, from the unit direction `air` in which that path leaves the camera
// centre (Snell's law: the component along the faces scales by n_air/n_water
// across parallel faces, whatever the glass). For kNone the straight ray.
Eigen::Vector3d DirectionToCamera(const Eigen::Vector3d& air, const FlatInterface& interface,
                                  RefractionMethod method) {
  if (method == RefractionMethod::kNone) return -air;
  const Eigen::Vector3d& normal = interface.normal;
  const Eigen::Vector3d lateral = (air - air.dot(normal) * normal) * (interface.n_air / interface.n_water);
  const double along = std::sqrt(std::max(0.0, 1.0 - lateral.squaredNorm()));
  return along * normal - lateral;
}

}  // namespace

void ContourOptions::Check() const {
  FISHMOCAP_CHECK(std::isfinite(max_spacing_px) && max_spacing_px > 0.0)
      << "max_spacing_px must be a positive number of pixels, not " << max_spacing_px;
  FISHMOCAP_CHECK(!(jacobian && refraction == RefractionMethod::kPaper))
      << "the paper refraction method has no derivative; use exact or none for contour Jacobians";
}

struct ContourWorkspace::Buffers {
  std::vector<Eigen::Vector3d> skinned;    // per vertex, world, metres
  std::vector<Affine34<double>> skinning;  // per joint
  std::vector<char> group_selected;        // per group
  std::vector<char> group_separate;        // per group: in ContourOptions::separate_groups
  std::vector<char> group_in_contour;      // per group: selected (ExtractWithSeparate's passes change group_selected)
  int stamp = 0;                           // increments per extraction
  // Per vertex, step 1: the pixel of the exact air direction (no visibility
  // checks) and the unit in-water direction towards the camera.
  std::vector<Eigen::Vector3d> vertex_air;  // RefractiveCamera::AirRayPixels
  std::vector<char> vertex_in_view;
  std::vector<Eigen::Vector2d> vertex_pixel;
  std::vector<Eigen::Vector3d> vertex_to_camera;
  std::vector<char> vertex_ok;
  // Per vertex of a silhouette edge, valid when *_stamp == stamp: the index
  // of its point in sample_points, and whether it is on the outer contour.
  std::vector<int> vertex_point_stamp;
  std::vector<int> vertex_point_index;
  std::vector<int> vertex_visible_stamp;
  std::vector<char> vertex_visible;
  std::vector<int> vertex_occluder;
  // Per triangle: 1 front-facing, 0 back-facing, -1 unknown (a vertex without pixel).
  std::vector<signed char> facing;
  std::vector<ScreenTriangle> screen;   // per triangle
  std::vector<char> screen_ok;          // per triangle: usable as an occluder (vertex pixels, non-zero area)
  // The occluder grid: cell (x, y) holds cell_items[cell_begin[c] .. cell_begin[c+1]).
  Eigen::Vector2d grid_origin = Eigen::Vector2d::Zero();
  double inverse_cell = 1.0;
  int grid_width = 0, grid_height = 0;
  std::vector<int> cell_begin;
  std::vector<int> cell_items;
  std::vector<int> occluders;                    // triangles with screen_ok, in order
  std::vector<std::array<int, 4>> cell_ranges;  // per occluder: its cells x0, y0, x1, y1
  // Step 3-5.
  std::vector<SilhouetteEdge> silhouette;
  std::vector<Eigen::Vector3d> sample_points;  // the silhouette edges' vertices and evenly spaced interior samples
  std::vector<Eigen::Vector2d> sample_pixels;  // RefractiveCamera::ProjectPoints of sample_points
  std::vector<Visibility> sample_visibility;
  std::vector<EdgeEntry> sequence;  // the silhouette edges' samples, edge after edge
  std::vector<EdgeEntry> merged;    // sequence with the probes, when there are any
  std::vector<Gap> gaps, next_gaps;
  std::vector<Probe> probes;
  std::vector<Crossing> crossings;
  std::vector<Eigen::Vector3d> bisection_points;  // per gap or crossing, one probe or bisection step
  std::vector<Eigen::Vector2d> bisection_pixels;
  std::vector<Visibility> bisection_visibility;
  std::vector<ContourSample> samples;
  std::vector<Run> runs;
  std::vector<int> link;            // per run end (2 r start, 2 r + 1 end): joined end or -1
  std::vector<char> link_at_vertex;  // per run end: joined at a shared mesh vertex
  std::vector<int> vertex_head;     // per vertex: first run end there, or -1
  std::vector<int> end_next;        // per run end: next run end at the same vertex
  std::vector<int> free_ends;
  std::vector<EndPair> end_pairs;
  std::vector<char> run_done;
  std::vector<std::array<Eigen::Vector2d, 2>> wedges;  // covered_by_fan's triangle wedges
  // Jacobians.
  std::vector<Jet> params_jet;
  std::vector<Affine34<Jet>> skinning_jet;
  std::vector<double> dskinning;      // joint × 12 entries × P
  std::vector<int> vertex_jacobian_stamp;
  std::vector<double> vertex_jacobian;  // vertex × 3 × P
  std::vector<Eigen::Vector3d> jacobian_points;            // per sample, world, metres
  std::vector<Eigen::Matrix<double, 2, 3>> dpixel_dpoint;  // per sample, pixels per metre
  int jacobian_stamp = 0;
};

ContourWorkspace::ContourWorkspace() : buffers_(std::make_unique<Buffers>()) {}
ContourWorkspace::~ContourWorkspace() = default;
const std::vector<Eigen::Vector3d>& ContourWorkspace::skinned_vertices() const {
  return buffers_->skinned;
}

ContourExtractor::ContourExtractor(const FishModel& model) {
  model.Check();
  const int num_vertices = int(model.vertices.size());
  rest_positions_.reserve(num_vertices);
  for (const Vertex& vertex : model.vertices) {
    rest_positions_.push_back(vertex.position);
    joints_.push_back(vertex.joints);
    weights_.push_back(vertex.weights);
  }
  // Edge keys (a, b, triangle), sorted so that the uses of one edge are adjacent.
  std::vector<std::array<int, 3>> uses;
  for (const MeshGroup& mesh_group : model.groups) {
    Group group;
    group.name = mesh_group.name;
    group.enabled = mesh_group.enabled;
    group.triangle_begin = int(triangles_.size());
    uses.clear();
    for (const Eigen::Vector3i& triangle : mesh_group.triangles) {
      const int index = int(triangles_.size());
      triangles_.push_back(triangle);
      for (int k = 0; k < 3; ++k) {
        const int a = triangle[k], b = triangle[(k + 1) % 3];
        if (a == b) continue;
        uses.push_back({std::min(a, b), std::max(a, b), index});
      }
    }
    group.triangle_end = int(triangles_.size());
    std::sort(uses.begin(), uses.end());
    group.edge_begin = int(edges_.size());
    for (size_t i = 0; i < uses.size();) {
      size_t j = i + 1;
      while (j < uses.size() && uses[j][0] == uses[i][0] && uses[j][1] == uses[i][1]) ++j;
      if (j - i > 2) ++num_non_manifold_edges_;
      edges_.push_back({uses[i][0], uses[i][1], uses[i][2], j - i >= 2 ? uses[i + 1][2] : -1});
      i = j;
    }
    group.edge_end = int(edges_.size());
    group.vertex_begin = int(group_vertices_.size());
    for (int t = group.triangle_begin; t < group.triangle_end; ++t) {
      for (int k = 0; k < 3; ++k) group_vertices_.push_back(triangles_[t][k]);
    }
    std::sort(group_vertices_.begin() + group.vertex_begin, group_vertices_.end());
    group_vertices_.erase(std::unique(group_vertices_.begin() + group.vertex_begin, group_vertices_.end()),
                          group_vertices_.end());
    group.vertex_end = int(group_vertices_.size());
    groups_.push_back(std::move(group));
  }
  triangle_group_.resize(triangles_.size());
  vertex_triangle_begin_.assign(num_vertices + 1, 0);
  for (int g = 0; g < num_groups(); ++g) {
    for (int t = groups_[g].triangle_begin; t < groups_[g].triangle_end; ++t) {
      triangle_group_[t] = g;
      for (int k = 0; k < 3; ++k) ++vertex_triangle_begin_[triangles_[t][k] + 1];
    }
  }
  for (int v = 0; v < num_vertices; ++v) vertex_triangle_begin_[v + 1] += vertex_triangle_begin_[v];
  vertex_triangles_.resize(vertex_triangle_begin_[num_vertices]);
  std::vector<int> fill(vertex_triangle_begin_.begin(), vertex_triangle_begin_.end() - 1);
  for (int t = 0; t < int(triangles_.size()); ++t) {
    for (int k = 0; k < 3; ++k) vertex_triangles_[fill[triangles_[t][k]]++] = t;
  }
}

void ContourExtractor::SelectGroups(const ContourOptions& options, ContourWorkspace* workspace) const {
  auto find = [&](const std::string& name) {
    size_t g = 0;
    while (g < groups_.size() && groups_[g].name != name) ++g;
    if (g == groups_.size()) {
      std::string known;
      for (const Group& group : groups_) known += (known.empty() ? "" : ", ") + group.name;
      FISHMOCAP_THROW("unknown mesh group '" << name << "' (the model has " << known << ")");
    }
    return g;
  };
  std::vector<char>& selected = workspace->buffers_->group_selected;
  std::vector<char>& separate = workspace->buffers_->group_separate;
  selected.assign(groups_.size(), 0);
  separate.assign(groups_.size(), 0);
  for (const std::string& name : options.separate_groups) separate[find(name)] = 1;
  if (options.groups.empty()) {
    for (size_t g = 0; g < groups_.size(); ++g) selected[g] = groups_[g].enabled;
    return;
  }
  for (const std::string& name : options.groups) selected[find(name)] = 1;
}

void ContourExtractor::ExtractWithSeparate(const RefractiveCamera& camera,
                                           const std::vector<Eigen::Vector3d>& vertices_in_world,
                                           const ContourOptions& options, ContourWorkspace* workspace,
                                           ModelContour* contour) const {
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  std::vector<char>& selected = buffers.group_selected;
  const std::vector<char>& separate = buffers.group_separate;
  buffers.group_in_contour = selected;
  const std::vector<char>& in_contour = buffers.group_in_contour;
  for (int g = 0; g < num_groups(); ++g) selected[g] = in_contour[g] && !separate[g];
  ExtractSelected(camera, vertices_in_world, options, false, workspace, contour);
  contour->num_outer_samples = int(contour->samples.size());
  for (int g = 0; g < num_groups(); ++g) {
    if (!in_contour[g] || !separate[g]) continue;
    for (int h = 0; h < num_groups(); ++h) selected[h] = h == g;
    ExtractSelected(camera, vertices_in_world, options, true, workspace, contour);
  }
}

void ContourExtractor::Extract(const RefractiveCamera& camera,
                               const std::vector<Eigen::Vector3d>& vertices_in_world,
                               const ContourOptions& options, ContourWorkspace* workspace,
                               ModelContour* contour) const {
  options.Check();
  SelectGroups(options, workspace);
  ExtractWithSeparate(camera, vertices_in_world, options, workspace, contour);
}

void ContourExtractor::ExtractPerGroup(const RefractiveCamera& camera,
                                       const std::vector<Eigen::Vector3d>& vertices_in_world,
                                       const ContourOptions& options, ContourWorkspace* workspace,
                                       std::vector<ModelContour>* contours) const {
  options.Check();
  SelectGroups(options, workspace);
  std::vector<char>& selected = workspace->buffers_->group_selected;
  int count = 0;
  for (char flag : selected) count += flag;
  contours->resize(count);
  int output = 0;
  for (int g = 0; g < num_groups(); ++g) {
    if (!selected[g]) continue;
    // Only flag 1 is extracted: set the other selected groups aside (2) for
    // this pass, then restore them.
    for (int h = 0; h < num_groups(); ++h) {
      if (h != g && selected[h]) selected[h] = 2;
    }
    ExtractSelected(camera, vertices_in_world, options, false, workspace, &(*contours)[output++]);
    for (int h = 0; h < num_groups(); ++h) {
      if (selected[h] == 2) selected[h] = 1;
    }
  }
}

void ContourExtractor::ExtractPosed(const FishRig& rig, const std::vector<double>& params,
                                    const RefractiveCamera& camera, const ContourOptions& options,
                                    ContourWorkspace* workspace, ModelContour* contour) const {
  options.Check();
  FISHMOCAP_CHECK_EQ(rig.num_vertices(), num_vertices()) << "the rig is not of this model";
  FISHMOCAP_CHECK_EQ(int(params.size()), rig.layout().Size()) << "pose parameter count";
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  buffers.skinning.resize(rig.num_joints());
  buffers.skinned.resize(num_vertices());
  rig.SkinningMatrices(params.data(), buffers.skinning.data());
  rig.SkinVertices(buffers.skinning.data(), buffers.skinned.data());
  SelectGroups(options, workspace);
  ExtractWithSeparate(camera, buffers.skinned, options, workspace, contour);
  if (options.jacobian) {
    ComputeJacobian(rig, params, camera, options, workspace, contour);
  } else {
    contour->jacobian.clear();
    contour->num_params = 0;
  }
}

void ContourExtractor::PrepareView(const RefractiveCamera& camera,
                                   const std::vector<Eigen::Vector3d>& vertices, RefractionMethod method,
                                   ContourWorkspace* workspace) const {
  FISHMOCAP_CHECK_EQ(int(vertices.size()), num_vertices()) << "one world position per model vertex";
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  const int num_v = num_vertices();
  const int num_t = int(triangles_.size());
  if (int(buffers.vertex_pixel.size()) != num_v) {
    buffers.vertex_air.assign(num_v, Eigen::Vector3d::Zero());
    buffers.vertex_in_view.assign(num_v, 0);
    buffers.vertex_pixel.assign(num_v, Eigen::Vector2d::Zero());
    buffers.vertex_to_camera.assign(num_v, Eigen::Vector3d::Zero());
    buffers.vertex_ok.assign(num_v, 0);
    buffers.vertex_point_stamp.assign(num_v, -1);
    buffers.vertex_point_index.assign(num_v, 0);
    buffers.vertex_visible_stamp.assign(num_v, -1);
    buffers.vertex_visible.assign(num_v, 0);
    buffers.vertex_occluder.assign(num_v, -1);
    buffers.vertex_head.assign(num_v, -1);
    buffers.vertex_jacobian_stamp.assign(num_v, -1);
  }
  if (int(buffers.facing.size()) != num_t) {
    buffers.facing.assign(num_t, -1);
    buffers.screen.resize(num_t);
    buffers.screen_ok.assign(num_t, 0);
  }
  ++buffers.stamp;
  const std::vector<char>& selected = buffers.group_selected;

  // Step 1: per vertex one exact solve for the air direction (all vertices in
  // one batch), giving the pixel of the occluder triangles and the in-water
  // direction towards the camera.
  camera.AirRayPixels(vertices.data(), num_v, method, buffers.vertex_air.data(), buffers.vertex_pixel.data(),
                      buffers.vertex_in_view.data());
  Eigen::Vector2d box_min(1e300, 1e300), box_max(-1e300, -1e300);
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int i = groups_[g].vertex_begin; i < groups_[g].vertex_end; ++i) {
      const int v = group_vertices_[i];
      const Eigen::Vector3d& air = buffers.vertex_air[v];
      buffers.vertex_ok[v] = buffers.vertex_in_view[v];
      if (!buffers.vertex_ok[v]) continue;
      buffers.vertex_to_camera[v] = DirectionToCamera(air.normalized(), camera.interface(), method);
      box_min = box_min.cwiseMin(buffers.vertex_pixel[v]);
      box_max = box_max.cwiseMax(buffers.vertex_pixel[v]);
    }
  }

  // Facing of every selected triangle (step 1, see the header) and its screen
  // triangle.
  buffers.occluders.clear();
  double box_area_sum = 0.0;  // of the occluders' pixel boxes, px²
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int t = groups_[g].triangle_begin; t < groups_[g].triangle_end; ++t) {
      const Eigen::Vector3i& tri = triangles_[t];
      buffers.facing[t] = -1;
      buffers.screen_ok[t] = 0;
      if (!buffers.vertex_ok[tri[0]] || !buffers.vertex_ok[tri[1]] || !buffers.vertex_ok[tri[2]]) continue;
      const Eigen::Vector3d& a = vertices[tri[0]];
      const Eigen::Vector3d& b = vertices[tri[1]];
      const Eigen::Vector3d& c = vertices[tri[2]];
      const Eigen::Vector3d normal = (b - a).cross(c - a);
      const double normal_squared = normal.squaredNorm();
      if (normal_squared > 0.0) {
        const Eigen::Vector3d& d0 = buffers.vertex_to_camera[tri[0]];
        const Eigen::Vector3d& d1 = buffers.vertex_to_camera[tri[1]];
        const Eigen::Vector3d& d2 = buffers.vertex_to_camera[tri[2]];
        const double s0 = normal.dot(d0), s1 = normal.dot(d1), s2 = normal.dot(d2);
        const double low_dot = std::min({s0, s1, s2}), high_dot = std::max({s0, s1, s2});
        // The direction at a point of the triangle departs from the
        // interpolation of the vertex directions by about the square of
        // their spread; the vertices decide when they agree by more.
        const Eigen::Vector3d mean = (d0 + d1 + d2) / 3.0;
        const double spread_squared =
            std::max({(d0 - mean).squaredNorm(), (d1 - mean).squaredNorm(), (d2 - mean).squaredNorm()});
        const double bound = spread_squared + 1e-6;
        const double clear_squared = bound * bound * normal_squared;
        Eigen::Vector3d to_camera;
        if (low_dot > 0.0 && low_dot * low_dot > clear_squared) {
          buffers.facing[t] = 1;
        } else if (high_dot < 0.0 && high_dot * high_dot > clear_squared) {
          buffers.facing[t] = 0;
        } else if (camera.ViewingDirectionInWater((a + b + c) / 3.0, method, &to_camera) == Visibility::kOk) {
          buffers.facing[t] = normal.dot(to_camera) >= 0.0;
        }
      }
      ScreenTriangle& screen = buffers.screen[t];
      for (int k = 0; k < 3; ++k) screen.p[k] = buffers.vertex_pixel[tri[k]];
      const double area = Cross(screen.p[1] - screen.p[0], screen.p[2] - screen.p[0]);
      if (area == 0.0) continue;
      const double orientation = area > 0.0 ? 1.0 : -1.0;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d& from = screen.p[k];
        const Eigen::Vector2d& to = screen.p[(k + 1) % 3];
        screen.normal_u[k] = orientation * (from.y() - to.y());
        screen.normal_v[k] = orientation * (to.x() - from.x());
        screen.offset[k] = screen.normal_u[k] * from.x() + screen.normal_v[k] * from.y();
      }
      screen.low = screen.p[0].cwiseMin(screen.p[1]).cwiseMin(screen.p[2]);
      screen.high = screen.p[0].cwiseMax(screen.p[1]).cwiseMax(screen.p[2]);
      buffers.screen_ok[t] = 1;
      buffers.occluders.push_back(t);
      box_area_sum += (screen.high - screen.low).prod();
    }
  }

  // The occluder grid over the box of the projected vertices: cells of the
  // side of a mean occluder box (at least 1 px), and at most about four cells
  // per occluder.
  const int num_occluders = int(buffers.occluders.size());
  const Eigen::Vector2d extent = (box_max - box_min).cwiseMax(1.0);
  const double cell = std::max({1.0, std::sqrt(box_area_sum / std::max(1, num_occluders)),
                                std::sqrt(extent.x() * extent.y() / (4.0 * std::max(1, num_occluders)))});
  buffers.grid_origin = box_min;
  buffers.inverse_cell = 1.0 / cell;
  const int width = buffers.grid_width = num_occluders ? int(extent.x() / cell) + 1 : 0;
  const int height = buffers.grid_height = num_occluders ? int(extent.y() / cell) + 1 : 0;
  const int num_cells = width * height;
  buffers.cell_begin.assign(num_cells + 1, 0);
  buffers.cell_ranges.resize(num_occluders);
  int* cell_begin = buffers.cell_begin.data();
  // Count the occluders of each cell, then fill the cells in order.
  for (int i = 0; i < num_occluders; ++i) {
    const ScreenTriangle& screen = buffers.screen[buffers.occluders[i]];
    const Eigen::Vector2d low = (screen.low - box_min) * buffers.inverse_cell;
    const Eigen::Vector2d high = (screen.high - box_min) * buffers.inverse_cell;
    std::array<int, 4>& range = buffers.cell_ranges[i];
    range = {std::clamp(int(low.x()), 0, width - 1), std::clamp(int(low.y()), 0, height - 1),
             std::clamp(int(high.x()), 0, width - 1), std::clamp(int(high.y()), 0, height - 1)};
    for (int y = range[1]; y <= range[3]; ++y) {
      int* row = cell_begin + y * width + 1;
      for (int x = range[0]; x <= range[2]; ++x) ++row[x];
    }
  }
  for (int c = 0; c < num_cells; ++c) cell_begin[c + 1] += cell_begin[c];
  buffers.cell_items.resize(cell_begin[num_cells]);
  int* cell_items = buffers.cell_items.data();
  for (int i = 0; i < num_occluders; ++i) {
    const std::array<int, 4> range = buffers.cell_ranges[i];
    const int t = buffers.occluders[i];
    for (int y = range[1]; y <= range[3]; ++y) {
      int* row = cell_begin + y * width;
      for (int x = range[0]; x <= range[2]; ++x) cell_items[row[x]++] = t;
    }
  }
  // The fill advanced every begin to the next cell's; shift back.
  for (int c = num_cells; c > 0; --c) cell_begin[c] = cell_begin[c - 1];
  if (num_cells > 0) cell_begin[0] = 0;
}

bool ContourExtractor::IsSilhouette(const Edge& edge, const ContourWorkspace& workspace) const {
  const std::vector<signed char>& facing = workspace.buffers_->facing;
  const int f0 = facing[edge.triangle_0];
  const int f1 = edge.triangle_1 < 0 ? -2 : facing[edge.triangle_1];
  return f0 >= 0 && f1 != -1 && f0 != f1;
}

void ContourExtractor::SilhouetteEdges(const RefractiveCamera& camera,
                                       const std::vector<Eigen::Vector3d>& vertices_in_world,
                                       const ContourOptions& options, ContourWorkspace* workspace,
                                       std::vector<std::array<int, 2>>* edges) const {
  options.Check();
  SelectGroups(options, workspace);
  PrepareView(camera, vertices_in_world, options.refraction, workspace);
  edges->clear();
  for (int g = 0; g < num_groups(); ++g) {
    if (workspace->buffers_->group_selected[g] != 1) continue;
    for (int e = groups_[g].edge_begin; e < groups_[g].edge_end; ++e) {
      if (IsSilhouette(edges_[e], *workspace)) edges->push_back({edges_[e].vertex_a, edges_[e].vertex_b});
    }
  }
}

void ContourExtractor::ExtractSelected(const RefractiveCamera& camera,
                                       const std::vector<Eigen::Vector3d>& vertices,
                                       const ContourOptions& options, bool append, ContourWorkspace* workspace,
                                       ModelContour* contour) const {
  PrepareView(camera, vertices, options.refraction, workspace);
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  const RefractionMethod method = options.refraction;
  const int stamp = buffers.stamp;
  const int num_cells = buffers.grid_width * buffers.grid_height;
  const std::vector<char>& selected = buffers.group_selected;

  // The occluder that `pixel` lies inside (on a side counts as inside), or
  // -1: the triangles of `edge` do not count, nor a triangle that shares a
  // vertex with the edge unless the pixel is deeper inside it than
  // `shared_margin` pixels. `at_vertex` (vertex_a, vertex_b or -1) says that
  // the pixel is that vertex's own: the triangles around it are then left to
  // covered_by_fan.
  auto occluder_at = [&](const Eigen::Vector2d& pixel, const Edge& edge, int at_vertex, double shared_margin) {
    if (num_cells == 0) return -1;
    const Eigen::Vector2d cell_position = (pixel - buffers.grid_origin) * buffers.inverse_cell;
    const int x = int(std::floor(cell_position.x())), y = int(std::floor(cell_position.y()));
    if (x < 0 || y < 0 || x >= buffers.grid_width || y >= buffers.grid_height) return -1;
    const int c = y * buffers.grid_width + x;
    for (int i = buffers.cell_begin[c]; i < buffers.cell_begin[c + 1]; ++i) {
      const int t = buffers.cell_items[i];
      if (t == edge.triangle_0 || t == edge.triangle_1 || !buffers.screen[t].Contains(pixel)) continue;
      const Eigen::Vector3i& tri = triangles_[t];
      if (at_vertex >= 0) {
        if (tri[0] == at_vertex || tri[1] == at_vertex || tri[2] == at_vertex) continue;
        return t;
      }
      const bool shares_vertex = tri[0] == edge.vertex_a || tri[1] == edge.vertex_a || tri[2] == edge.vertex_a ||
                                 tri[0] == edge.vertex_b || tri[1] == edge.vertex_b || tri[2] == edge.vertex_b;
      if (shares_vertex && buffers.screen[t].Depth(pixel) <= shared_margin) continue;
      return t;
    }
    return -1;
  };

  // True when the projected triangles around vertex v cover a whole
  // neighbourhood of its pixel, so that the vertex lies inside the union even
  // though it is on the boundary of each of them (the end of a silhouette
  // curve behind the surface). Each triangle covers the wedge between the
  // directions to its other two vertices; the wedges cover every direction
  // when each wedge's clockwise side is continued by another wedge.
  auto covered_by_fan = [&](int v) {
    const Eigen::Vector2d& center = buffers.vertex_pixel[v];
    buffers.wedges.clear();
    for (int i = vertex_triangle_begin_[v]; i < vertex_triangle_begin_[v + 1]; ++i) {
      const int t = vertex_triangles_[i];
      if (selected[triangle_group_[t]] != 1 || !buffers.screen_ok[t]) continue;
      const Eigen::Vector3i& tri = triangles_[t];
      const int k = tri[0] == v ? 0 : (tri[1] == v ? 1 : 2);
      std::array<Eigen::Vector2d, 2> wedge = {buffers.screen[t].p[(k + 1) % 3] - center,
                                              buffers.screen[t].p[(k + 2) % 3] - center};
      if (Cross(wedge[0], wedge[1]) < 0.0) std::swap(wedge[0], wedge[1]);
      buffers.wedges.push_back(wedge);
    }
    const int count = int(buffers.wedges.size());
    for (int i = 0; i < count; ++i) {
      const Eigen::Vector2d& start = buffers.wedges[i][0];
      bool continued = false;
      for (int j = 0; j < count && !continued; ++j) {
        continued = j != i && Cross(buffers.wedges[j][0], start) > 0.0 && Cross(start, buffers.wedges[j][1]) >= 0.0;
      }
      if (!continued) return false;
    }
    return count > 0;
  };

  // Steps 2-4: silhouette edges, their samples, and the runs that stay visible.
  // (a) The silhouette edges; the points of their vertices and evenly spaced
  //     interior samples, projected in one batch.
  buffers.samples.clear();
  buffers.runs.clear();
  buffers.silhouette.clear();
  buffers.sample_points.clear();
  buffers.crossings.clear();
  if (!append) contour->num_silhouette_edges = 0;
  auto add_vertex_point = [&](int v) {
    if (buffers.vertex_point_stamp[v] == stamp) return;
    buffers.vertex_point_stamp[v] = stamp;
    buffers.vertex_point_index[v] = int(buffers.sample_points.size());
    buffers.sample_points.push_back(vertices[v]);
  };
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int e = groups_[g].edge_begin; e < groups_[g].edge_end; ++e) {
      const Edge& edge = edges_[e];
      if (!IsSilhouette(edge, *workspace)) continue;
      ++contour->num_silhouette_edges;
      SilhouetteEdge silhouette;
      silhouette.edge = e;
      const Eigen::Vector2d& chord_a = buffers.vertex_pixel[edge.vertex_a];
      const Eigen::Vector2d& chord_b = buffers.vertex_pixel[edge.vertex_b];
      const double chord = (chord_b - chord_a).norm();
      silhouette.chord_direction = (chord_b - chord_a) / std::max(chord, 1e-300);
      // Equal steps in t give steps in pixels that vary along the edge with
      // perspective; 5% headroom keeps every step below the limit.
      silhouette.steps = std::max(1, int(std::ceil(1.05 * chord / options.max_spacing_px)));
      silhouette.first_sample = int(buffers.sample_points.size());
      const Eigen::Vector3d& a = vertices[edge.vertex_a];
      const Eigen::Vector3d& b = vertices[edge.vertex_b];
      for (int k = 1; k < silhouette.steps; ++k) {
        const double t = double(k) / silhouette.steps;
        buffers.sample_points.push_back((1.0 - t) * a + t * b);
      }
      add_vertex_point(edge.vertex_a);
      add_vertex_point(edge.vertex_b);
      buffers.silhouette.push_back(silhouette);
    }
  }
  const int num_points = int(buffers.sample_points.size());
  buffers.sample_pixels.resize(num_points);
  buffers.sample_visibility.resize(num_points);
  camera.ProjectPoints(buffers.sample_points.data(), num_points, method, buffers.sample_pixels.data(),
                       buffers.sample_visibility.data());
  contour->num_projected_samples = (append ? contour->num_projected_samples : 0) + num_points;

  // The occluder of the sample of `silhouette` at parameter t, with exact
  // pixel `pixel`, or -1 when it is visible. The sag of the projected curve
  // away from the chord between the vertex pixels bounds how deep a triangle
  // sharing a vertex with the edge may cover it without hiding it.
  auto sample_occluder = [&](const SilhouetteEdge& silhouette, double t, const Eigen::Vector2d& pixel) {
    const Edge& edge = edges_[silhouette.edge];
    const Eigen::Vector2d chord_point =
        (1.0 - t) * buffers.vertex_pixel[edge.vertex_a] + t * buffers.vertex_pixel[edge.vertex_b];
    const double sag = std::abs(Cross(silhouette.chord_direction, pixel - chord_point));
    return occluder_at(pixel, edge, -1, std::max(sag, kSharedVertexFloorPx));
  };
  // Whether vertex v is on the outer contour (vertex_visible[v]), decided once
  // per extraction (it does not depend on the edge); returns the occluder that
  // hides it, -1 when none does (also when the triangles around it do). The
  // occlusion tests use the pixel of step 1, which is the same exact
  // projection.
  auto vertex_occluder = [&](int v, const Edge& edge) {
    if (buffers.vertex_visible_stamp[v] != stamp) {
      buffers.vertex_visible_stamp[v] = stamp;
      buffers.vertex_occluder[v] = -1;
      buffers.vertex_visible[v] = buffers.sample_visibility[buffers.vertex_point_index[v]] == Visibility::kOk;
      if (buffers.vertex_visible[v]) {
        buffers.vertex_occluder[v] = occluder_at(buffers.vertex_pixel[v], edge, v, /*shared_margin=*/0.0);
        buffers.vertex_visible[v] = buffers.vertex_occluder[v] < 0 && !covered_by_fan(v);
      }
    }
    return buffers.vertex_occluder[v];
  };
  // Whether a visible piece of the edge may lie between hidden entries a and
  // b: not when one occluder holds both pixels (a triangle is convex), nor
  // when their occluders share a side (neighbours of one surface).
  const auto may_leave_gap = [&](const EdgeEntry& a, const EdgeEntry& b) {
    if (a.visible || b.visible || a.occluder < 0 || b.occluder < 0 || a.occluder == b.occluder) return false;
    if (buffers.screen[a.occluder].Contains(b.pixel) || buffers.screen[b.occluder].Contains(a.pixel)) return false;
    const Eigen::Vector3i& p = triangles_[a.occluder];
    const Eigen::Vector3i& q = triangles_[b.occluder];
    int shared = 0;
    for (int i = 0; i < 3; ++i) shared += p[i] == q[0] || p[i] == q[1] || p[i] == q[2];
    return shared < 2;
  };

  // (b) The visibility of every regular sample, with the occluder that hides
  //     it (-1: none known).
  buffers.sequence.clear();
  for (SilhouetteEdge& silhouette : buffers.silhouette) {
    const Edge& edge = edges_[silhouette.edge];
    silhouette.first_entry = int(buffers.sequence.size());
    for (int k = 0; k <= silhouette.steps; ++k) {
      EdgeEntry entry;
      entry.t = k == silhouette.steps ? 1.0 : double(k) / silhouette.steps;
      if (k == 0 || k == silhouette.steps) {
        const int v = k == 0 ? edge.vertex_a : edge.vertex_b;
        entry.pixel = buffers.sample_pixels[buffers.vertex_point_index[v]];
        entry.occluder = vertex_occluder(v, edge);
        entry.visible = buffers.vertex_visible[v];
      } else {
        const int index = silhouette.first_sample + k - 1;
        entry.pixel = buffers.sample_pixels[index];
        entry.visible = buffers.sample_visibility[index] == Visibility::kOk;
        if (entry.visible) entry.occluder = sample_occluder(silhouette, entry.t, entry.pixel);
        entry.visible = entry.visible && entry.occluder < 0;
      }
      buffers.sequence.push_back(entry);
    }
    silhouette.num_entries = silhouette.steps + 1;
  }

  // (c) Gaps: two consecutive hidden samples whose occluders may leave a
  //     visible piece between them (a notch or hole of the union narrower than
  //     the sample spacing) get a probe at their midpoint, then between the
  //     probe and each of them, down to kGapProbeLevels levels; the probes of
  //     one level are projected in one batch.
  buffers.gaps.clear();
  for (int s = 0; s < int(buffers.silhouette.size()) && options.find_narrow_gaps; ++s) {
    const SilhouetteEdge& silhouette = buffers.silhouette[s];
    for (int k = 1; k <= silhouette.steps; ++k) {
      const EdgeEntry& a = buffers.sequence[silhouette.first_entry + k - 1];
      const EdgeEntry& b = buffers.sequence[silhouette.first_entry + k];
      if (may_leave_gap(a, b)) buffers.gaps.push_back({s, a, b});
    }
  }
  // Projects, in one batch, the points at parameter t_of(i) on silhouette edge
  // silhouette_of(i), i < count, into bisection_pixels and _visibility.
  auto project_edge_points = [&](int count, auto silhouette_of, auto t_of) {
    buffers.bisection_points.resize(count);
    buffers.bisection_pixels.resize(count);
    buffers.bisection_visibility.resize(count);
    for (int i = 0; i < count; ++i) {
      const Edge& edge = edges_[buffers.silhouette[silhouette_of(i)].edge];
      const double t = t_of(i);
      buffers.bisection_points[i] = (1.0 - t) * vertices[edge.vertex_a] + t * vertices[edge.vertex_b];
    }
    camera.ProjectPoints(buffers.bisection_points.data(), count, method, buffers.bisection_pixels.data(),
                         buffers.bisection_visibility.data());
    contour->num_projected_samples += count;
  };
  buffers.probes.clear();
  for (int level = 0; level < kGapProbeLevels && !buffers.gaps.empty(); ++level) {
    const int num_gaps = int(buffers.gaps.size());
    project_edge_points(
        num_gaps, [&](int i) { return buffers.gaps[i].silhouette; },
        [&](int i) { return 0.5 * (buffers.gaps[i].a.t + buffers.gaps[i].b.t); });
    buffers.next_gaps.clear();
    for (int i = 0; i < num_gaps; ++i) {
      const Gap& gap = buffers.gaps[i];
      Probe probe;
      probe.silhouette = gap.silhouette;
      probe.entry.t = 0.5 * (gap.a.t + gap.b.t);
      probe.entry.pixel = buffers.bisection_pixels[i];
      if (buffers.bisection_visibility[i] == Visibility::kOk) {
        probe.entry.occluder = sample_occluder(buffers.silhouette[gap.silhouette], probe.entry.t, probe.entry.pixel);
        probe.entry.visible = probe.entry.occluder < 0;
      }
      buffers.probes.push_back(probe);
      if (probe.entry.visible) continue;
      if (may_leave_gap(gap.a, probe.entry)) buffers.next_gaps.push_back({gap.silhouette, gap.a, probe.entry});
      if (may_leave_gap(probe.entry, gap.b)) buffers.next_gaps.push_back({gap.silhouette, probe.entry, gap.b});
    }
    buffers.gaps.assign(buffers.next_gaps.begin(), buffers.next_gaps.end());
  }
  // The probes join their edges' sequences, in order of the edge parameter.
  const std::vector<EdgeEntry>& entries = buffers.probes.empty() ? buffers.sequence : buffers.merged;
  if (!buffers.probes.empty()) {
    std::sort(buffers.probes.begin(), buffers.probes.end(), [](const Probe& x, const Probe& y) {
      return x.silhouette != y.silhouette ? x.silhouette < y.silhouette : x.entry.t < y.entry.t;
    });
    buffers.merged.clear();
    size_t next_probe = 0;
    for (int s = 0; s < int(buffers.silhouette.size()); ++s) {
      SilhouetteEdge& silhouette = buffers.silhouette[s];
      const int first = int(buffers.merged.size());
      for (int i = 0; i < silhouette.num_entries; ++i) {
        const EdgeEntry& entry = buffers.sequence[silhouette.first_entry + i];
        while (next_probe < buffers.probes.size() && buffers.probes[next_probe].silhouette == s &&
               buffers.probes[next_probe].entry.t < entry.t) {
          buffers.merged.push_back(buffers.probes[next_probe++].entry);
        }
        buffers.merged.push_back(entry);
      }
      silhouette.first_entry = first;
      silhouette.num_entries = int(buffers.merged.size()) - first;
    }
  }

  // (d) A crossing between each visible sample and a hidden neighbour; where
  //     the edge passes behind another part of the fish, its visible end by
  //     bisection, all crossings' points of one step in one batch.
  for (int s = 0; s < int(buffers.silhouette.size()); ++s) {
    const SilhouetteEdge& silhouette = buffers.silhouette[s];
    for (int i = 1; i < silhouette.num_entries; ++i) {
      const EdgeEntry& previous = entries[silhouette.first_entry + i - 1];
      const EdgeEntry& entry = entries[silhouette.first_entry + i];
      if (entry.visible == previous.visible) continue;
      const EdgeEntry& visible = entry.visible ? entry : previous;
      buffers.crossings.push_back({s, visible.t, entry.visible ? previous.t : entry.t, visible.pixel});
    }
  }
  const int num_crossings = int(buffers.crossings.size());
  for (int step = 0; step < kCrossingBisections && num_crossings > 0; ++step) {
    project_edge_points(
        num_crossings, [&](int c) { return buffers.crossings[c].silhouette; },
        [&](int c) { return 0.5 * (buffers.crossings[c].t_visible + buffers.crossings[c].t_hidden); });
    for (int c = 0; c < num_crossings; ++c) {
      Crossing& crossing = buffers.crossings[c];
      const double t = 0.5 * (crossing.t_visible + crossing.t_hidden);
      const Eigen::Vector2d& pixel = buffers.bisection_pixels[c];
      if (buffers.bisection_visibility[c] == Visibility::kOk &&
          sample_occluder(buffers.silhouette[crossing.silhouette], t, pixel) < 0) {
        crossing.t_visible = t;
        crossing.pixel_visible = pixel;
      } else {
        crossing.t_hidden = t;
      }
    }
  }

  // (e) The runs of visible samples along each edge, each with the crossings
  //     at its ends, in order along the edge.
  int next_crossing = 0;
  for (const SilhouetteEdge& silhouette : buffers.silhouette) {
    const Edge& edge = edges_[silhouette.edge];
    auto append = [&](double t, const Eigen::Vector2d& pixel) {
      ContourSample sample;
      sample.vertex_a = edge.vertex_a;
      sample.vertex_b = edge.vertex_b;
      sample.t = t;
      sample.pixel = pixel;
      buffers.samples.push_back(sample);
    };
    // The crossing sample next to parameter t, unless the bisection found no
    // visible point past it.
    auto append_crossing = [&](double t) {
      const Crossing& crossing = buffers.crossings[next_crossing++];
      if (crossing.t_visible != t) append(crossing.t_visible, crossing.pixel_visible);
    };
    auto close_run = [&]() {
      Run& run = buffers.runs.back();
      run.end = int(buffers.samples.size());
      run.end_vertex = buffers.samples.back().t == 1.0 ? edge.vertex_b : -1;
    };
    const EdgeEntry* previous = nullptr;
    for (int i = 0; i < silhouette.num_entries; ++i) {
      const EdgeEntry& entry = entries[silhouette.first_entry + i];
      const bool previous_visible = previous != nullptr && previous->visible;
      if (entry.visible && !previous_visible) {
        buffers.runs.push_back({int(buffers.samples.size()), 0, entry.t == 0.0 ? edge.vertex_a : -1, -1});
        if (previous != nullptr) append_crossing(entry.t);
        append(entry.t, entry.pixel);
      } else if (entry.visible) {
        append(entry.t, entry.pixel);
      } else if (previous_visible) {
        append_crossing(previous->t);
        close_run();
      }
      previous = &entry;
    }
    if (previous != nullptr && previous->visible) close_run();
  }

  // Step 5: join run ends. End 2 r is the start of run r, 2 r + 1 its end.
  const int num_runs = int(buffers.runs.size());
  buffers.link.assign(2 * num_runs, -1);
  buffers.link_at_vertex.assign(2 * num_runs, 0);
  buffers.end_next.assign(2 * num_runs, -1);
  auto end_vertex = [&](int end) {
    const Run& run = buffers.runs[end / 2];
    return end % 2 == 0 ? run.start_vertex : run.end_vertex;
  };
  auto end_pixel = [&](int end) -> const Eigen::Vector2d& {
    const Run& run = buffers.runs[end / 2];
    return buffers.samples[end % 2 == 0 ? run.begin : run.end - 1].pixel;
  };
  for (int end = 0; end < 2 * num_runs; ++end) {
    const int v = end_vertex(end);
    if (v < 0) continue;
    buffers.end_next[end] = buffers.vertex_head[v];
    buffers.vertex_head[v] = end;
  }
  for (int end = 0; end < 2 * num_runs; ++end) {
    const int v = end_vertex(end);
    if (v < 0 || buffers.vertex_head[v] < 0) continue;
    // Pair the ends at this vertex in list order; an odd one stays free.
    int first = buffers.vertex_head[v];
    while (first >= 0 && buffers.end_next[first] >= 0) {
      const int second = buffers.end_next[first];
      buffers.link[first] = second;
      buffers.link[second] = first;
      buffers.link_at_vertex[first] = buffers.link_at_vertex[second] = 1;
      first = buffers.end_next[second];
    }
    buffers.vertex_head[v] = -1;
  }
  buffers.free_ends.clear();
  for (int end = 0; end < 2 * num_runs; ++end) {
    if (buffers.link[end] < 0) buffers.free_ends.push_back(end);
  }
  buffers.end_pairs.clear();
  const double join_squared = 4.0 * options.max_spacing_px * options.max_spacing_px;
  for (size_t i = 0; i < buffers.free_ends.size(); ++i) {
    for (size_t j = i + 1; j < buffers.free_ends.size(); ++j) {
      const int end_0 = buffers.free_ends[i], end_1 = buffers.free_ends[j];
      if (end_0 / 2 == end_1 / 2) continue;
      const double distance_squared = (end_pixel(end_0) - end_pixel(end_1)).squaredNorm();
      if (distance_squared <= join_squared) buffers.end_pairs.push_back({distance_squared, end_0, end_1});
    }
  }
  std::sort(buffers.end_pairs.begin(), buffers.end_pairs.end());
  for (const EndPair& pair : buffers.end_pairs) {
    if (buffers.link[pair.end_0] >= 0 || buffers.link[pair.end_1] >= 0) continue;
    buffers.link[pair.end_0] = pair.end_1;
    buffers.link[pair.end_1] = pair.end_0;
  }

  // Walk the chains: first from the free ends (open polylines), then the
  // remaining cycles (closed polylines).
  if (!append) {
    contour->samples.clear();
    contour->polylines.clear();
  }
  buffers.run_done.assign(num_runs, 0);
  auto walk = [&](int entry) {
    ContourPolyline polyline;
    polyline.begin = int(contour->samples.size());
    bool skip_first = false;
    while (true) {
      const int r = entry / 2;
      buffers.run_done[r] = 1;
      const Run& run = buffers.runs[r];
      if (entry % 2 == 0) {
        for (int s = run.begin + skip_first; s < run.end; ++s) contour->samples.push_back(buffers.samples[s]);
      } else {
        for (int s = run.end - 1 - skip_first; s >= run.begin; --s) contour->samples.push_back(buffers.samples[s]);
      }
      const int exit = entry ^ 1;
      const int next = buffers.link[exit];
      if (next < 0) break;
      if (buffers.run_done[next / 2]) {
        polyline.closed = true;
        // A cycle closed at a vertex repeats the first sample last.
        if (buffers.link_at_vertex[exit] && int(contour->samples.size()) > polyline.begin + 1) {
          contour->samples.pop_back();
        }
        break;
      }
      skip_first = buffers.link_at_vertex[exit];
      entry = next;
    }
    polyline.end = int(contour->samples.size());
    contour->polylines.push_back(polyline);
  };
  for (int end = 0; end < 2 * num_runs; ++end) {
    if (buffers.link[end] < 0 && !buffers.run_done[end / 2]) walk(end);
  }
  for (int r = 0; r < num_runs; ++r) {
    if (!buffers.run_done[r]) walk(2 * r);
  }
}

void ContourExtractor::ComputeJacobian(const FishRig& rig, const std::vector<double>& params,
                                       const RefractiveCamera& camera, const ContourOptions& options,
                                       ContourWorkspace* workspace, ModelContour* contour) const {
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  const int num_params = int(params.size());
  const int num_joints = rig.num_joints();
  // d skinning matrix / d params for every joint, kJetLanes parameters per pass.
  buffers.params_jet.resize(num_params);
  buffers.skinning_jet.resize(num_joints);
  buffers.dskinning.resize(size_t(num_joints) * 12 * num_params);
  for (int first = 0; first < num_params; first += kJetLanes) {
    for (int p = 0; p < num_params; ++p) {
      buffers.params_jet[p] = p >= first && p < first + kJetLanes ? Jet(params[p], p - first) : Jet(params[p]);
    }
    rig.SkinningMatrices(buffers.params_jet.data(), buffers.skinning_jet.data());
    const int lanes = std::min(kJetLanes, num_params - first);
    for (int j = 0; j < num_joints; ++j) {
      for (int entry = 0; entry < 12; ++entry) {
        const Jet& value = buffers.skinning_jet[j](entry / 4, entry % 4);
        double* row = buffers.dskinning.data() + (size_t(j) * 12 + entry) * num_params + first;
        for (int lane = 0; lane < lanes; ++lane) row[lane] = value.v[lane];
      }
    }
  }
  // d vertex / d params (3×P, row-major), once per vertex used by a sample.
  buffers.vertex_jacobian.resize(size_t(num_vertices()) * 3 * num_params);
  const int stamp = ++buffers.jacobian_stamp;
  auto vertex_jacobian = [&](int v) -> const double* {
    double* out = buffers.vertex_jacobian.data() + size_t(v) * 3 * num_params;
    if (buffers.vertex_jacobian_stamp[v] == stamp) return out;
    buffers.vertex_jacobian_stamp[v] = stamp;
    std::fill(out, out + 3 * num_params, 0.0);
    const Eigen::Vector3d& rest = rest_positions_[v];
    const double homogeneous[4] = {rest.x(), rest.y(), rest.z(), 1.0};
    for (int i = 0; i < 4; ++i) {
      const double weight = weights_[v][i];
      if (weight == 0.0) continue;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) {
          const double* d = buffers.dskinning.data() + (size_t(joints_[v][i]) * 12 + r * 4 + c) * num_params;
          const double factor = weight * homogeneous[c];
          for (int p = 0; p < num_params; ++p) out[r * num_params + p] += factor * d[p];
        }
      }
    }
    return out;
  };
  const std::vector<Eigen::Vector3d>& vertices = buffers.skinned;
  contour->num_params = num_params;
  contour->jacobian.resize(contour->samples.size() * 2 * num_params);
  // d pixel / d point of every sample in one batch; samples are visible
  // points, so no visibility checks are repeated.
  const int num_samples = int(contour->samples.size());
  buffers.jacobian_points.resize(num_samples);
  buffers.dpixel_dpoint.resize(num_samples);
  for (int s = 0; s < num_samples; ++s) {
    const ContourSample& sample = contour->samples[s];
    buffers.jacobian_points[s] = (1.0 - sample.t) * vertices[sample.vertex_a] + sample.t * vertices[sample.vertex_b];
  }
  camera.ProjectionJacobians(buffers.jacobian_points.data(), num_samples, options.refraction,
                             buffers.dpixel_dpoint.data());
  for (int s = 0; s < num_samples; ++s) {
    const ContourSample& sample = contour->samples[s];
    const Eigen::Matrix<double, 2, 3>& dpixel_dpoint = buffers.dpixel_dpoint[s];
    double* out = contour->jacobian.data() + s * 2 * num_params;
    const double* da = vertex_jacobian(sample.vertex_a);
    const double* db = vertex_jacobian(sample.vertex_b);
    for (int p = 0; p < num_params; ++p) {
      const Eigen::Vector3d dpoint((1.0 - sample.t) * da[p] + sample.t * db[p],
                                   (1.0 - sample.t) * da[num_params + p] + sample.t * db[num_params + p],
                                   (1.0 - sample.t) * da[2 * num_params + p] + sample.t * db[2 * num_params + p]);
      const Eigen::Vector2d dpixel = dpixel_dpoint * dpoint;
      out[p] = dpixel.x();
      out[num_params + p] = dpixel.y();
    }
  }
}

}  // namespace fishmocap
