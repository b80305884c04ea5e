#include "fishmocap/silhouette/model_contour.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "fishmocap/silhouette/triangle_coverage.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Where a sample's visibility is tested (step 4): this far beside its edge's
// chord, pixels, so that the chord's own triangles are on known sides; and
// for a vertex, this far along the chord from it, pixels (at most a quarter
// of the chord), so that the edges around the vertex are on known sides too.
constexpr double kSideOffsetPx = 1e-6;
constexpr double kVertexInsetPx = 1e-3;

// A run of consecutive kept samples along one edge.
struct Run {
  int begin, end;    // range in Buffers::samples
  int start_vertex;  // model vertex at the first sample (t = 0), or -1
  int end_vertex;    // model vertex at the last sample (t = 1), or -1
};

// A silhouette edge to sample: `steps` equal steps in the edge parameter, the
// interior ones at first_sample.. in Buffers::sample_points, and its chord
// between the vertex pixels.
struct SilhouetteEdge {
  int edge;
  int steps;
  int first_sample;  // in Buffers::sample_points
  // Its samples in order along the edge, Buffers::entries[first_entry ..
  // first_entry + steps].
  int first_entry = 0;
  Eigen::Vector2d chord_direction;  // unit, from vertex_a's pixel to vertex_b's
  double chord_length = 0.0;        // pixels
  // Visibility is tested beside the chord, on its left (Cross(chord, x) > 0)
  // or right, where this many of the edge's own triangles lie.
  bool test_left = false;
  int own_on_test_side = 0;
};

// A sample of a silhouette edge: parameter, exact pixel, and how many
// triangles other than the edge's own cover it (-1: it has no pixel).
struct EdgeEntry {
  double t = 0.0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  int others = -1;
  bool visible() const { return others == 0; }
};

// Where the count of other triangles reaches or leaves 0 between entries
// entry - 1 and entry of a silhouette edge: the outer contour starts or ends
// there, at edge parameter t.
struct Crossing {
  int silhouette;  // in Buffers::silhouette
  int entry;       // in Buffers::entries
  double t;
  bool starts_visible;  // the contour starts here (else it ends here)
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
Eigen::Vector3d DirectionToCamera(const Eigen::Vector3d& air, const FlatInterface& interface, RefractionMethod method) {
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
  // Per vertex, step 1: the exact air direction and its pixel (no visibility
  // checks).
  std::vector<Eigen::Vector3d> vertex_air;  // RefractiveCamera::AirRayPixels
  std::vector<char> vertex_in_view;         // 1 where vertex_pixel is set
  std::vector<Eigen::Vector2d> vertex_pixel;
  // Per vertex of a sampled edge, valid when vertex_point_stamp == stamp:
  // the index of its point in sample_points.
  std::vector<int> vertex_point_stamp;
  std::vector<int> vertex_point_index;
  // Per triangle: the sign of the area of its projection (its vertex pixels
  // in vertex order), 0 when a vertex has no pixel.
  std::vector<signed char> screen_side;
  // Step 2 for the selected groups: the edges sampled for the outer contour.
  std::vector<int> contour_edges;
  // How many projected triangles of the selected groups cover a pixel.
  TriangleCoverage coverage;
  std::vector<TriangleCoverage::Crossing> coverage_crossings;
  // Step 3-5.
  std::vector<SilhouetteEdge> silhouette;
  std::vector<Eigen::Vector3d> sample_points;  // the sampled edges' vertices and evenly spaced interior samples
  std::vector<Eigen::Vector2d> sample_pixels;  // RefractiveCamera::ProjectPoints of sample_points
  std::vector<Visibility> sample_visibility;
  std::vector<EdgeEntry> entries;  // the silhouette edges' samples, edge after edge
  std::vector<Crossing> crossings;
  std::vector<Eigen::Vector3d> crossing_points;  // per crossing, world, metres
  std::vector<Eigen::Vector2d> crossing_pixels;
  std::vector<Visibility> crossing_visibility;
  std::vector<ContourSample> samples;
  std::vector<Run> runs;
  std::vector<int> link;             // per run end (2 r start, 2 r + 1 end): joined end or -1
  std::vector<char> link_at_vertex;  // per run end: joined at a shared mesh vertex
  std::vector<int> vertex_head;      // per vertex: first run end there, or -1
  std::vector<int> end_next;         // per run end: next run end at the same vertex
  std::vector<int> free_ends;
  std::vector<EndPair> end_pairs;
  std::vector<char> run_done;
  // Jacobians.
  SkinningJacobian skinning_jacobian;  // at ComputeJacobian's pose
  std::vector<int> all_params;         // 0 … P−1, when ContourOptions::jacobian_params is empty
  std::vector<int> vertex_jacobian_stamp;
  std::vector<double> vertex_jacobian;                     // vertex × 3 × A (FishRig::VertexJacobian)
  std::vector<Eigen::Vector3d> jacobian_points;            // per sample, world, metres
  std::vector<Eigen::Matrix<double, 2, 3>> dpixel_dpoint;  // per sample, pixels per metre
  int jacobian_stamp = 0;
};

ContourWorkspace::ContourWorkspace() : buffers_(std::make_unique<Buffers>()) {}
ContourWorkspace::~ContourWorkspace() = default;
const std::vector<Eigen::Vector3d>& ContourWorkspace::skinned_vertices() const { return buffers_->skinned; }

ContourExtractor::ContourExtractor(const FishModel& model) {
  model.Check();
  num_vertices_ = int(model.vertices.size());
  // Edge keys (a, b, triangle), sorted so that the uses of one edge are
  // adjacent.
  std::vector<std::array<int, 3>> uses;
  edge_use_begin_.push_back(0);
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
      edges_.push_back({uses[i][0], uses[i][1], uses[i][2], j - i >= 2 ? uses[i + 1][2] : -1, 0, false});
      for (size_t k = i; k < j; ++k) {
        const Eigen::Vector3i& triangle = triangles_[uses[k][2]];
        bool forward = false;
        for (int corner = 0; corner < 3; ++corner) {
          forward = forward || (triangle[corner] == uses[k][0] && triangle[(corner + 1) % 3] == uses[k][1]);
        }
        edge_uses_.push_back({uses[k][2], forward ? 1 : -1});
      }
      edge_use_begin_.push_back(int(edge_uses_.size()));
      Edge& added = edges_.back();
      const EdgeUse* first_use = edge_uses_.data() + edge_use_begin_[edges_.size() - 1];
      added.direction_0 = first_use[0].direction;
      added.two_opposite_uses = j - i == 2 && first_use[0].direction == -first_use[1].direction;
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

void ContourExtractor::Extract(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices_in_world,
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

// Skins the model with `rig` at `params` into the workspace's skinned
// vertices, after checking them against this model.
void ContourExtractor::SkinInto(const FishRig& rig, const std::vector<double>& params, const ContourOptions& options,
                                ContourWorkspace* workspace) const {
  options.Check();
  FISHMOCAP_CHECK_EQ(rig.num_vertices(), num_vertices()) << "the rig is not of this model";
  FISHMOCAP_CHECK_EQ(int(params.size()), rig.layout().Size()) << "pose parameter count";
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  buffers.skinning.resize(rig.num_joints());
  buffers.skinned.resize(num_vertices());
  rig.SkinningMatrices(params.data(), buffers.skinning.data());
  rig.SkinVertices(buffers.skinning.data(), buffers.skinned.data());
}

void ContourExtractor::ExtractPosed(const FishRig& rig, const std::vector<double>& params,
                                    const RefractiveCamera& camera, const ContourOptions& options,
                                    ContourWorkspace* workspace, ModelContour* contour) const {
  SkinInto(rig, params, options, workspace);
  SelectGroups(options, workspace);
  ExtractWithSeparate(camera, workspace->buffers_->skinned, options, workspace, contour);
  if (options.jacobian) {
    ComputeJacobian(rig, params, camera, options, workspace, contour);
  } else {
    contour->jacobian.clear();
    contour->num_params = 0;
  }
}

void ContourExtractor::ContourJacobian(const FishRig& rig, const std::vector<double>& params,
                                       const RefractiveCamera& camera, const ContourOptions& options,
                                       ContourWorkspace* workspace, ModelContour* contour) const {
  // The workspace's skinned vertices may be another fish's (several fish
  // share a view's workspace).
  SkinInto(rig, params, options, workspace);
  ComputeJacobian(rig, params, camera, options, workspace, contour);
}

void ContourExtractor::PrepareView(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices,
                                   RefractionMethod method, ContourWorkspace* workspace) const {
  FISHMOCAP_CHECK_EQ(int(vertices.size()), num_vertices()) << "one world position per model vertex";
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  const int num_v = num_vertices();
  const int num_t = int(triangles_.size());
  if (int(buffers.vertex_pixel.size()) != num_v) {
    buffers.vertex_air.assign(num_v, Eigen::Vector3d::Zero());
    buffers.vertex_in_view.assign(num_v, 0);
    buffers.vertex_pixel.assign(num_v, Eigen::Vector2d::Zero());
    buffers.vertex_point_stamp.assign(num_v, -1);
    buffers.vertex_point_index.assign(num_v, 0);
    buffers.vertex_head.assign(num_v, -1);
    buffers.vertex_jacobian_stamp.assign(num_v, -1);
  }
  if (int(buffers.screen_side.size()) != num_t) buffers.screen_side.assign(num_t, 0);
  ++buffers.stamp;
  const std::vector<char>& selected = buffers.group_selected;
  const std::vector<char>& in_view = buffers.vertex_in_view;

  // Step 1: per vertex one exact solve for the air direction (all vertices in
  // one batch), giving its pixel; the orientation of each projected triangle.
  camera.AirRayPixels(vertices.data(), num_v, method, buffers.vertex_air.data(), buffers.vertex_pixel.data(),
                      buffers.vertex_in_view.data());
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int t = groups_[g].triangle_begin; t < groups_[g].triangle_end; ++t) {
      const Eigen::Vector3i& tri = triangles_[t];
      buffers.screen_side[t] = 0;
      if (!in_view[tri[0]] || !in_view[tri[1]] || !in_view[tri[2]]) continue;
      const Eigen::Vector2d& p0 = buffers.vertex_pixel[tri[0]];
      const double screen_area = Cross(buffers.vertex_pixel[tri[1]] - p0, buffers.vertex_pixel[tri[2]] - p0);
      buffers.screen_side[t] = (screen_area > 0.0) - (screen_area < 0.0);
    }
  }

  // Step 2: the sampled edges, those of nonzero weight, and the coverage of
  // the projected triangles whose vertices all have pixels: every edge,
  // weighted by its triangles on its left less those on its right
  // (triangle_coverage.h).
  TriangleCoverage& coverage = buffers.coverage;
  coverage.Clear();
  buffers.contour_edges.clear();
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int e = groups_[g].edge_begin; e < groups_[g].edge_end; ++e) {
      const Edge& edge = edges_[e];
      int weight = 0;
      if (edge.two_opposite_uses) {
        weight = edge.direction_0 * (buffers.screen_side[edge.triangle_0] - buffers.screen_side[edge.triangle_1]);
      } else {
        for (int i = edge_use_begin_[e]; i < edge_use_begin_[e + 1]; ++i) {
          weight += edge_uses_[i].direction * buffers.screen_side[edge_uses_[i].triangle];
        }
      }
      if (weight == 0) continue;
      coverage.AddEdge(buffers.vertex_pixel[edge.vertex_a], buffers.vertex_pixel[edge.vertex_b], weight);
      buffers.contour_edges.push_back(e);
    }
  }
  coverage.Build();
}

void ContourExtractor::SilhouetteEdges(const RefractiveCamera& camera,
                                       const std::vector<Eigen::Vector3d>& vertices_in_world,
                                       const ContourOptions& options, ContourWorkspace* workspace,
                                       std::vector<std::array<int, 2>>* edges) const {
  options.Check();
  SelectGroups(options, workspace);
  PrepareView(camera, vertices_in_world, options.refraction, workspace);
  const RefractionMethod method = options.refraction;
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  const std::vector<char>& selected = buffers.group_selected;
  const std::vector<char>& in_view = buffers.vertex_in_view;
  // Per vertex the unit in-water direction towards the camera; per triangle
  // 1 front-facing, 0 back-facing, -1 unknown (a vertex without pixel).
  std::vector<Eigen::Vector3d> to_camera_at(num_vertices(), Eigen::Vector3d::Zero());
  std::vector<signed char> facing(triangles_.size(), -1);
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int i = groups_[g].vertex_begin; i < groups_[g].vertex_end; ++i) {
      const int v = group_vertices_[i];
      if (in_view[v]) {
        to_camera_at[v] = DirectionToCamera(buffers.vertex_air[v].normalized(), camera.interface(), method);
      }
    }
  }
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int t = groups_[g].triangle_begin; t < groups_[g].triangle_end; ++t) {
      const Eigen::Vector3i& tri = triangles_[t];
      if (!in_view[tri[0]] || !in_view[tri[1]] || !in_view[tri[2]]) continue;
      const Eigen::Vector3d& a = vertices_in_world[tri[0]];
      const Eigen::Vector3d& b = vertices_in_world[tri[1]];
      const Eigen::Vector3d& c = vertices_in_world[tri[2]];
      const Eigen::Vector3d normal = (b - a).cross(c - a);
      const double normal_squared = normal.squaredNorm();
      if (normal_squared == 0.0) continue;
      const Eigen::Vector3d& d0 = to_camera_at[tri[0]];
      const Eigen::Vector3d& d1 = to_camera_at[tri[1]];
      const Eigen::Vector3d& d2 = to_camera_at[tri[2]];
      const double s0 = normal.dot(d0), s1 = normal.dot(d1), s2 = normal.dot(d2);
      const double low_dot = std::min({s0, s1, s2}), high_dot = std::max({s0, s1, s2});
      // The direction at a point of the triangle departs from the
      // interpolation of the vertex directions by about the square of their
      // spread (the largest distance of a vertex direction from their mean);
      // the vertices decide when they agree by more. The spread is at most
      // 2/3 of the largest distance between two unit directions, whose
      // square is 2 - 2 cos.
      const double spread_squared = (4.0 / 9.0) * (2.0 - 2.0 * std::min({d0.dot(d1), d0.dot(d2), d1.dot(d2)}));
      const double bound = spread_squared + 1e-6;
      const double clear_squared = bound * bound * normal_squared;
      Eigen::Vector3d to_camera;
      if (low_dot > 0.0 && low_dot * low_dot > clear_squared) {
        facing[t] = 1;
      } else if (high_dot < 0.0 && high_dot * high_dot > clear_squared) {
        facing[t] = 0;
      } else if (camera.ViewingDirectionInWater((a + b + c) / 3.0, method, &to_camera) == Visibility::kOk) {
        facing[t] = normal.dot(to_camera) >= 0.0;
      }
    }
  }
  // Front against back, or a boundary edge of a triangle that faces either
  // way.
  edges->clear();
  for (int g = 0; g < num_groups(); ++g) {
    if (selected[g] != 1) continue;
    for (int e = groups_[g].edge_begin; e < groups_[g].edge_end; ++e) {
      const Edge& edge = edges_[e];
      const int f0 = facing[edge.triangle_0];
      const int f1 = edge.triangle_1 < 0 ? -2 : facing[edge.triangle_1];
      if (f0 >= 0 && f1 != -1 && f0 != f1) edges->push_back({edge.vertex_a, edge.vertex_b});
    }
  }
}

void ContourExtractor::ExtractSelected(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices,
                                       const ContourOptions& options, bool append, ContourWorkspace* workspace,
                                       ModelContour* contour) const {
  PrepareView(camera, vertices, options.refraction, workspace);
  SampleEdges(camera, vertices, options, append, workspace, contour);
  CountCoverage(camera, vertices, options, workspace, contour);
  CollectRuns(workspace);
  JoinRunEnds(options, workspace);
  WalkChains(append, workspace, contour);
}

void ContourExtractor::SampleEdges(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices,
                                   const ContourOptions& options, bool append, ContourWorkspace* workspace,
                                   ModelContour* contour) const {
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  const int stamp = buffers.stamp;
  buffers.silhouette.clear();
  buffers.sample_points.clear();
  if (!append) contour->num_sampled_edges = 0;
  auto add_vertex_point = [&](int v) {
    if (buffers.vertex_point_stamp[v] == stamp) return;
    buffers.vertex_point_stamp[v] = stamp;
    buffers.vertex_point_index[v] = int(buffers.sample_points.size());
    buffers.sample_points.push_back(vertices[v]);
  };
  contour->num_sampled_edges += int(buffers.contour_edges.size());
  for (int e : buffers.contour_edges) {
    const Edge& edge = edges_[e];
    SilhouetteEdge silhouette;
    silhouette.edge = e;
    const Eigen::Vector2d& chord_a = buffers.vertex_pixel[edge.vertex_a];
    const Eigen::Vector2d chord = buffers.vertex_pixel[edge.vertex_b] - chord_a;
    // Not 0: a sampled edge has a triangle of nonzero projected area.
    silhouette.chord_length = chord.norm();
    silhouette.chord_direction = chord / silhouette.chord_length;
    // Coverage is tested on the side of the chord with fewer of the edge's
    // own triangles: on a fold, the side without them, where the
    // triangles around its vertices do not reach either.
    int own_left = 0, own_right = 0;
    for (int i = edge_use_begin_[e]; i < edge_use_begin_[e + 1]; ++i) {
      const int side = edge_uses_[i].direction * buffers.screen_side[edge_uses_[i].triangle];
      own_left += side > 0;
      own_right += side < 0;
    }
    silhouette.test_left = own_left < own_right;
    silhouette.own_on_test_side = std::min(own_left, own_right);
    // Equal steps in t give steps in pixels that vary along the edge with
    // perspective; 5% headroom keeps every step below the limit.
    silhouette.steps = std::max(1, int(std::ceil(1.05 * silhouette.chord_length / options.max_spacing_px)));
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
  const int num_points = int(buffers.sample_points.size());
  buffers.sample_pixels.resize(num_points);
  buffers.sample_visibility.resize(num_points);
  camera.ProjectPoints(buffers.sample_points.data(), num_points, options.refraction, buffers.sample_pixels.data(),
                       buffers.sample_visibility.data());
  contour->num_projected_samples = (append ? contour->num_projected_samples : 0) + num_points;
}

void ContourExtractor::CountCoverage(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices,
                                     const ContourOptions& options, ContourWorkspace* workspace,
                                     ModelContour* contour) const {
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  TriangleCoverage& coverage = buffers.coverage;
  // The count is taken along the chord, just beside it on the side with
  // fewer of the edge's own triangles: at one end from the coverage grid,
  // then along the chord from the edges it crosses (exactly), and a
  // sample's count is the count at its foot on the chord. A vertex is tested
  // a little way into the edge. Crossings are kept between a visible and a
  // hidden sample, and with find_narrow_gaps between any two, for visible or
  // hidden pieces shorter than the spacing; the edge parameter there is
  // interpolated between the two samples' by the position along the chord.
  // Next to a sample without a pixel, the contour ends at the last sample
  // that has one.
  buffers.crossings.clear();
  buffers.entries.clear();
  for (int s = 0; s < int(buffers.silhouette.size()); ++s) {
    SilhouetteEdge& silhouette = buffers.silhouette[s];
    const Edge& edge = edges_[silhouette.edge];
    const Eigen::Vector2d& chord_a = buffers.vertex_pixel[edge.vertex_a];
    const Eigen::Vector2d& direction = silhouette.chord_direction;
    const double length = silhouette.chord_length;
    const Eigen::Vector2d side_offset =
        (silhouette.test_left ? -kSideOffsetPx : kSideOffsetPx) * Eigen::Vector2d(direction.y(), -direction.x());
    const double inset = std::min(kVertexInsetPx, 0.25 * length);
    const double span = length - 2.0 * inset;
    const Eigen::Vector2d start = chord_a + inset * direction + side_offset;
    coverage.Crossings(start, start + span * direction, &buffers.coverage_crossings);
    const std::vector<TriangleCoverage::Crossing>& steps = buffers.coverage_crossings;
    auto position = [&](size_t c) { return inset + steps[c].fraction * span; };
    // The walk along the chord: the count of other triangles at `walk_along`,
    // and the next crossing past it.
    double walk_along = inset;
    int walk_others = coverage.Count(start) - silhouette.own_on_test_side;
    size_t next = 0;
    silhouette.first_entry = int(buffers.entries.size());
    for (int k = 0; k <= silhouette.steps; ++k) {
      EdgeEntry entry;
      entry.t = k == silhouette.steps ? 1.0 : double(k) / silhouette.steps;
      const bool at_vertex = k == 0 || k == silhouette.steps;
      const int index = at_vertex ? buffers.vertex_point_index[k == 0 ? edge.vertex_a : edge.vertex_b]
                                  : silhouette.first_sample + k - 1;
      entry.pixel = buffers.sample_pixels[index];
      const bool has_pixel = buffers.sample_visibility[index] == Visibility::kOk;
      const double foot = has_pixel ? direction.dot(entry.pixel - chord_a) : entry.t * length;
      const double along = k == 0 ? inset : at_vertex ? length - inset : std::clamp(foot, inset, length - inset);
      const EdgeEntry* previous = k > 0 ? &buffers.entries.back() : nullptr;
      const int entry_index = int(buffers.entries.size());
      const size_t first_crossing = buffers.crossings.size();
      if (along >= walk_along) {
        for (; next < steps.size() && position(next) < along; ++next) {
          const bool was_visible = walk_others == 0;
          walk_others += steps[next].change;
          if (previous != nullptr && was_visible != (walk_others == 0)) {
            const double fraction = (position(next) - walk_along) / (along - walk_along);
            buffers.crossings.push_back(
                {s, entry_index, previous->t + fraction * (entry.t - previous->t), walk_others == 0});
          }
        }
      } else {  // the feet went back along the chord
        for (; next > 0 && position(next - 1) >= along; --next) walk_others -= steps[next - 1].change;
      }
      walk_along = along;
      if (has_pixel) entry.others = walk_others;
      const bool kept = previous != nullptr && previous->others >= 0 && has_pixel &&
                        (previous->visible() != entry.visible() || options.find_narrow_gaps);
      if (!kept) {
        buffers.crossings.resize(first_crossing);
      } else if (buffers.crossings.size() == first_crossing && previous->visible() != entry.visible()) {
        // Where the feet went back, no crossing is located: cross half-way.
        buffers.crossings.push_back({s, entry_index, 0.5 * (previous->t + entry.t), entry.visible()});
      }
      buffers.entries.push_back(entry);
    }
  }
  const int num_crossings = int(buffers.crossings.size());
  buffers.crossing_points.resize(num_crossings);
  buffers.crossing_pixels.resize(num_crossings);
  buffers.crossing_visibility.resize(num_crossings);
  for (int c = 0; c < num_crossings; ++c) {
    const Crossing& crossing = buffers.crossings[c];
    const Edge& edge = edges_[buffers.silhouette[crossing.silhouette].edge];
    buffers.crossing_points[c] = (1.0 - crossing.t) * vertices[edge.vertex_a] + crossing.t * vertices[edge.vertex_b];
  }
  camera.ProjectPoints(buffers.crossing_points.data(), num_crossings, options.refraction,
                       buffers.crossing_pixels.data(), buffers.crossing_visibility.data());
  contour->num_projected_samples += num_crossings;
}

void ContourExtractor::CollectRuns(ContourWorkspace* workspace) const {
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  buffers.samples.clear();
  buffers.runs.clear();
  const int num_crossings = int(buffers.crossings.size());
  int next_crossing = 0;
  for (int s = 0; s < int(buffers.silhouette.size()); ++s) {
    const SilhouetteEdge& silhouette = buffers.silhouette[s];
    const Edge& edge = edges_[silhouette.edge];
    auto append = [&](double t, const Eigen::Vector2d& pixel) {
      ContourSample sample;
      sample.vertex_a = edge.vertex_a;
      sample.vertex_b = edge.vertex_b;
      sample.t = t;
      sample.pixel = pixel;
      buffers.samples.push_back(sample);
    };
    bool in_run = false;
    auto open_run = [&](int start_vertex) {
      buffers.runs.push_back({int(buffers.samples.size()), 0, start_vertex, -1});
      in_run = true;
    };
    auto close_run = [&]() {
      Run& run = buffers.runs.back();
      run.end = int(buffers.samples.size());
      if (run.end == run.begin) {
        buffers.runs.pop_back();
      } else {
        run.end_vertex = buffers.samples.back().t == 1.0 ? edge.vertex_b : -1;
      }
      in_run = false;
    };
    for (int i = silhouette.first_entry; i <= silhouette.first_entry + silhouette.steps; ++i) {
      for (; next_crossing < num_crossings && buffers.crossings[next_crossing].silhouette == s &&
             buffers.crossings[next_crossing].entry == i;
           ++next_crossing) {
        const Crossing& crossing = buffers.crossings[next_crossing];
        if (crossing.starts_visible) open_run(-1);
        if (buffers.crossing_visibility[next_crossing] == Visibility::kOk) {
          append(crossing.t, buffers.crossing_pixels[next_crossing]);
        }
        if (!crossing.starts_visible) close_run();
      }
      const EdgeEntry& entry = buffers.entries[i];
      if (entry.visible()) {
        if (!in_run) open_run(entry.t == 0.0 ? edge.vertex_a : -1);
        append(entry.t, entry.pixel);
      } else if (in_run) {
        close_run();
      }
    }
    if (in_run) close_run();
  }
}

void ContourExtractor::JoinRunEnds(const ContourOptions& options, ContourWorkspace* workspace) const {
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  // End 2 r is the start of run r, 2 r + 1 its end.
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
}

void ContourExtractor::WalkChains(bool append, ContourWorkspace* workspace, ModelContour* contour) const {
  ContourWorkspace::Buffers& buffers = *workspace->buffers_;
  const int num_runs = int(buffers.runs.size());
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
  // The differentiated parameters: options.jacobian_params, or all.
  const std::vector<int>* differentiated = &options.jacobian_params;
  if (differentiated->empty()) {
    buffers.all_params.resize(size_t(num_params));
    for (int p = 0; p < num_params; ++p) buffers.all_params[size_t(p)] = p;
    differentiated = &buffers.all_params;
  }
  rig.ComputeSkinningJacobian(params.data(), *differentiated, &buffers.skinning_jacobian);
  const std::vector<int>& active = buffers.skinning_jacobian.active();
  const int num_active = int(active.size());
  // d vertex / d active params (3×A, row-major), once per vertex used by a sample.
  buffers.vertex_jacobian.resize(size_t(num_vertices()) * 3 * num_active);
  const int stamp = ++buffers.jacobian_stamp;
  auto vertex_jacobian = [&](int v) -> const double* {
    double* out = buffers.vertex_jacobian.data() + size_t(v) * 3 * num_active;
    if (buffers.vertex_jacobian_stamp[v] == stamp) return out;
    buffers.vertex_jacobian_stamp[v] = stamp;
    rig.VertexJacobian(buffers.skinning_jacobian, v, out);
    return out;
  };
  const std::vector<Eigen::Vector3d>& vertices = buffers.skinned;
  contour->num_params = num_params;
  contour->jacobian.assign(contour->samples.size() * 2 * num_params, 0.0);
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
    for (int q = 0; q < num_active; ++q) {
      const Eigen::Vector3d dpoint((1.0 - sample.t) * da[q] + sample.t * db[q],
                                   (1.0 - sample.t) * da[num_active + q] + sample.t * db[num_active + q],
                                   (1.0 - sample.t) * da[2 * num_active + q] + sample.t * db[2 * num_active + q]);
      const Eigen::Vector2d dpixel = dpixel_dpoint * dpoint;
      out[active[size_t(q)]] = dpixel.x();
      out[num_params + active[size_t(q)]] = dpixel.y();
    }
  }
}

}  // namespace fishmocap
