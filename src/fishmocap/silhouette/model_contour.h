// The outer contour of a posed fish model in one refractive camera, by the
// edge-buffer method of the reference (section 4.1, after Buchanan & Sousa,
// "The edge buffer", NPAR 2000).
//
// Steps of one extraction (ContourExtractor::Extract):
//   1. Facing. Each vertex gets one exact solve for its air direction
//      (RefractiveCamera::AirRayPixels, all vertices in one batch), which
//      gives its pixel through the REFRACTED path (the straight ray for
//      RefractionMethod::kNone). A projected triangle is the straight triangle
//      of its vertex pixels, and the sign of its area (vertex order, u right,
//      v down) is its facing: negative when the in-water light paths towards
//      the camera leave from its outer side (right-hand rule, fish_model.h).
//      For a triangle across which the in-water viewing direction hardly
//      varies, that is when its outward normal has a positive dot product
//      with that direction. A triangle with a vertex without a pixel, or of
//      zero projected area, has no projection.
//   2. Sampled edges: the edges of nonzero weight in triangle_coverage.h,
//      where the count of covering triangles changes, so the only edges the
//      outer contour (step 4) can lie on. They are the silhouette edges, where
//      the projected triangles of the same mesh group fold over (a
//      front-facing and a back-facing triangle meet); the boundary edges of
//      open groups; and edges next to a triangle without projection. The edge
//      adjacency is built once, in the ContourExtractor constructor.
//      SilhouetteEdges() decides facing by the in-water direction at each
//      triangle instead; the sets differ at near-grazing triangles, where the
//      outer contour follows the folds, and next to triangles without
//      projection.
//   3. Sampling. An edge between skinned vertices A and B is sampled at
//      parameters t with pixel = Project((1−t)·A + t·B): the 3-D segment is
//      interpolated and every sample projected exactly, so the samples follow
//      the curve a straight edge becomes under refraction. Consecutive samples
//      along an edge are at most ContourOptions::max_spacing_px apart. The
//      vertices and evenly spaced samples of all sampled edges are
//      projected in one batch (RefractiveCamera::ProjectPoints).
//   4. Outer contour. The projected triangles of the selected groups are the
//      straight triangles of their vertex pixels; the outer contour is the
//      boundary of their union, the contour that a binary mask of the fish
//      shows. A sample is kept when no triangle but its edge's own covers it:
//      the count of covering triangles comes from the edges' winding numbers
//      (TriangleCoverage), taken just beside the edge's chord on the side
//      with fewer of its own triangles, at the sample's foot on the chord.
//      Along a chord the count changes only where it crosses another edge,
//      so the crossings are exact: where an edge passes behind another part
//      of the fish the contour continues to that point (its edge parameter
//      interpolated between the neighbouring samples', then projected; all
//      crossings in one batch). With find_narrow_gaps, pieces shorter than
//      the sample spacing are kept too (a notch or hole of the union, e.g.
//      between a fin's edge and the body's).
//   5. Ordering. Kept runs of samples are chained into polylines: runs that end
//      at the same mesh vertex join there, and the remaining free ends (the
//      crossings of step 4) join their nearest free end within
//      2·max_spacing_px. A chain that comes back to its start is closed.
//
// Pixels follow docs/conventions.md: OpenCV's convention, the centre of pixel
// (0,0) at (0,0), u right, v down. Points are in the world (tank) frame, metres.
//
// The extraction does not allocate once the workspace and the output have
// grown to the size of the problem (reuse both across calls).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/model/fish_model.h"
#include "fishmocap/model/fish_rig.h"

namespace fishmocap {

struct ContourOptions {
  // Largest distance between consecutive samples along a silhouette edge,
  // pixels, > 0. The reference interpolates to 1 px.
  double max_spacing_px = 1.0;
  // Camera model for facing and projection. kPaper has no derivatives.
  RefractionMethod refraction = RefractionMethod::kExact;
  // Names of the mesh groups that make up the fish; empty = the groups that
  // are enabled in the FishModel. Disabled groups can be named here.
  std::vector<std::string> groups;
  // Of the selected groups, those taken on their own (Extract and
  // ExtractPosed): the contour is then the outer contour of the other
  // selected groups, followed by each of these groups' own outer contour
  // (reference 4.8). For semi-transparent fins that a segmentation finds in
  // some views or frames and not in others: an observed point then matches
  // the body's contour where the fin is missing, and the fin's where it is
  // seen. Names must be of the model's groups; unselected ones are ignored.
  std::vector<std::string> separate_groups;
  // Also compute d pixel / d pose parameters of every sample (ExtractPosed only).
  bool jacobian = false;
  // The parameters (PoseLayout indices, ascending, each < the layout's
  // Size()) whose columns of the Jacobian are computed; the other columns
  // are 0. Empty: all. A fit that holds some parameters fixed saves their
  // columns' work.
  std::vector<int> jacobian_params;
  // Keep the visible and hidden pieces of an edge that are shorter than the
  // sample spacing (step 4). Off, notches and holes of the union narrower
  // than about max_spacing_px may be missed; the fits turn it off, since
  // they compare with segmented silhouettes, whose holes are filled.
  bool find_narrow_gaps = true;

  // Throws fishmocap::Error for max_spacing_px <= 0 or not finite, and for
  // jacobian with RefractionMethod::kPaper.
  void Check() const;
};

// One point of the contour: the exact projection of a point on a silhouette
// edge of the skinned mesh.
struct ContourSample {
  int vertex_a = 0;  // model vertex indices of the edge (vertex_a < vertex_b)
  int vertex_b = 0;
  double t = 0.0;    // in [0, 1]: the 3-D point is (1 − t)·A + t·B (skinned positions)
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // pixels
};

// A run of ModelContour::samples in order along the contour. Consecutive
// samples on the same edge are at most max_spacing_px apart; where the chain
// passes from one edge to another at a crossing (step 5) the step can reach
// 2·max_spacing_px.
struct ContourPolyline {
  int begin = 0;  // first sample index
  int end = 0;    // one past the last sample index
  // True when the last sample joins the first (the first is not repeated).
  bool closed = false;
};

// The outer contour of the fish in one camera (with separate groups, followed
// by those groups' own outer contours).
struct ModelContour {
  // All samples, polyline after polyline.
  std::vector<ContourSample> samples;
  std::vector<ContourPolyline> polylines;
  // With ContourOptions::jacobian: for sample s, the 2×P Jacobian d pixel /
  // d params (pixels per parameter unit, P = num_params, params in
  // PoseLayout order), row-major at jacobian[(2 s + row) P + p]. Otherwise empty.
  std::vector<double> jacobian;
  int num_params = 0;
  // Statistics of the extraction.
  int num_sampled_edges = 0;  // step 2, of the selected groups, before occlusion
  // Points of the sampled edges (step 2) projected exactly, hidden ones
  // included: the edges' vertices, their evenly spaced samples and the
  // crossings.
  int num_projected_samples = 0;
  // Samples [0, num_outer_samples) (and the polylines over them) are the
  // outer contour of the selected groups but the separate ones; the
  // separate groups' own contours follow (ContourOptions::separate_groups).
  // All samples without separate groups.
  int num_outer_samples = 0;

  // The 2×P Jacobian of sample s (valid while `jacobian` is unchanged).
  Eigen::Map<const Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor>> SampleJacobian(
      int s) const {
    return {jacobian.data() + 2 * num_params * s, 2, num_params};
  }
};

// Buffers of the extraction, reused across calls. One per thread; the content
// between calls is unspecified.
class ContourWorkspace {
 public:
  ContourWorkspace();
  ~ContourWorkspace();
  ContourWorkspace(const ContourWorkspace&) = delete;
  ContourWorkspace& operator=(const ContourWorkspace&) = delete;

  // Skinned world positions of ExtractPosed's last call (one per model vertex).
  const std::vector<Eigen::Vector3d>& skinned_vertices() const;

 private:
  friend class ContourExtractor;
  struct Buffers;
  std::unique_ptr<Buffers> buffers_;
};

// Edge adjacency of one FishModel and the contour extraction. Built once per
// model; the const methods are thread-safe given one workspace per thread.
class ContourExtractor {
 public:
  // Throws fishmocap::Error when the model fails FishModel::Check(). Edges of
  // three or more triangles (non-manifold) are paired by their first two
  // triangles; num_non_manifold_edges() counts them.
  explicit ContourExtractor(const FishModel& model);

  // The outer contour of the selected groups, posed at `vertices_in_world`
  // (one skinned world position per model vertex, metres), in `camera`.
  // Samples whose point is not visible (any Visibility other than kOk) are
  // dropped, and so are triangles with a vertex that has no pixel. Throws
  // fishmocap::Error for invalid options, a wrong vertex count or an unknown
  // group name. Options::jacobian is ignored here.
  void Extract(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices_in_world,
               const ContourOptions& options, ContourWorkspace* workspace,
               ModelContour* contour) const;

  // The contour of each selected group on its own (the body and each fin
  // separately, reference 4.8): (*contours)[i] is that of the i-th selected
  // group, in the model's group order. Otherwise as Extract.
  void ExtractPerGroup(const RefractiveCamera& camera,
                       const std::vector<Eigen::Vector3d>& vertices_in_world,
                       const ContourOptions& options, ContourWorkspace* workspace,
                       std::vector<ModelContour>* contours) const;

  // Skins the model with `rig` (built from the same model) at `params`
  // (rig.layout().Size() values, PoseLayout order), then Extract. With
  // options.jacobian it also fills contour->jacobian:
  //   d pixel / d params = J_project(P) · ((1 − t) dA/dparams + t dB/dparams),
  // P = (1 − t)A + tB, with (a, b, t) of each sample held fixed; dA/dparams
  // from the rig (FishRig::VertexJacobian) and J_project from RefractiveCamera::ProjectionJacobians (analytic, all
  // samples in one batch).
  void ExtractPosed(const FishRig& rig, const std::vector<double>& params,
                    const RefractiveCamera& camera, const ContourOptions& options,
                    ContourWorkspace* workspace, ModelContour* contour) const;

  // The Jacobian of `contour`, extracted by ExtractPosed, for another rig of
  // the same model that poses the same vertices at `params` (its layout, e.g.
  // FishRig::WithJointBends): the contour's samples are kept and its
  // jacobian and num_params are replaced, as ExtractPosed with
  // options.jacobian would fill them for that rig. Throws as ExtractPosed.
  void ContourJacobian(const FishRig& rig, const std::vector<double>& params, const RefractiveCamera& camera,
                       const ContourOptions& options, ContourWorkspace* workspace, ModelContour* contour) const;

  // The silhouette edges of the selected groups by the reference's facing
  // rule (section 4.1), before any occlusion, as model vertex pairs (a < b),
  // in the extractor's edge order: edges shared by a front-facing and a
  // back-facing triangle, plus boundary edges of open groups. A triangle faces
  // the camera when its outward normal (right-hand rule, fish_model.h) has a
  // non-negative dot product with the in-water direction towards the camera
  // at its centroid (RefractiveCamera::ViewingDirectionInWater; the straight
  // ray for kNone); it is decided by its vertices' directions when they all
  // lie on one side of its plane by more than the square of their spread (the
  // order by which the direction inside it departs from their
  // interpolation). For inspection: it allocates, and Extract does not use
  // it (step 2). Throws as Extract.
  void SilhouetteEdges(const RefractiveCamera& camera,
                       const std::vector<Eigen::Vector3d>& vertices_in_world,
                       const ContourOptions& options, ContourWorkspace* workspace,
                       std::vector<std::array<int, 2>>* edges) const;

  int num_vertices() const { return num_vertices_; }
  int num_groups() const { return int(groups_.size()); }
  int num_non_manifold_edges() const { return num_non_manifold_edges_; }

 private:
  // An edge of one group and the (one or two) triangles that use it.
  struct Edge {
    int vertex_a, vertex_b;  // vertex_a < vertex_b
    int triangle_0, triangle_1;  // global triangle indices; triangle_1 = -1 on a boundary
    // The direction of triangle_0's use (EdgeUse), and whether the edge has
    // just the two triangles, their vertex orders running it opposite ways
    // (the rule on a consistently wound surface).
    int direction_0;
    bool two_opposite_uses;
  };
  struct Group {
    std::string name;
    bool enabled;
    int triangle_begin, triangle_end;  // range in triangles_
    int edge_begin, edge_end;          // range in edges_
    int vertex_begin, vertex_end;      // range in group_vertices_
  };

  void SelectGroups(const ContourOptions& options, ContourWorkspace* workspace) const;
  // Steps 1-2 for the selected groups: vertex pixels, triangle facing, the
  // sampled edges, and the coverage of the projected triangles (step 4).
  void PrepareView(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices_in_world,
                   RefractionMethod method, ContourWorkspace* workspace) const;
  // Steps 1-5 for the groups flagged 1; with `append`, the samples,
  // polylines and statistics are added to those in *contour. The steps
  // below run in this order, each on the workspace the previous one filled.
  void ExtractSelected(const RefractiveCamera& camera,
                       const std::vector<Eigen::Vector3d>& vertices_in_world,
                       const ContourOptions& options, bool append, ContourWorkspace* workspace,
                       ModelContour* contour) const;
  // Step 3, after PrepareView: for each sampled edge its chord, the side of
  // the chord where coverage is tested and its equal steps in the edge
  // parameter (the workspace's silhouette edges); the points of the edges'
  // vertices and interior samples, projected in one batch. Sets (with
  // `append`, adds to) contour->num_sampled_edges and num_projected_samples.
  void SampleEdges(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices_in_world,
                   const ContourOptions& options, bool append, ContourWorkspace* workspace,
                   ModelContour* contour) const;
  // Step 4: every sample's count of the covering triangles other than its
  // edge's own (the workspace's edge entries, edge after edge), and the
  // crossings where that count reaches or leaves 0 (ordered by edge and
  // entry), projected in one batch; adds them to
  // contour->num_projected_samples.
  void CountCoverage(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& vertices_in_world,
                     const ContourOptions& options, ContourWorkspace* workspace, ModelContour* contour) const;
  // Step 4, end: the runs of visible samples along each edge, with the
  // visible crossings at their ends, in order along the edge; a run records
  // the mesh vertex it starts or ends at (t = 0 or 1).
  void CollectRuns(ContourWorkspace* workspace) const;
  // Step 5: links the run ends, first those at a shared mesh vertex (in
  // pairs), then the free ends to their nearest free end within
  // 2·max_spacing_px (closest pairs first).
  void JoinRunEnds(const ContourOptions& options, ContourWorkspace* workspace) const;
  // Step 5, end: the chains of linked runs as polylines of *contour (with
  // `append`, after those there): the open chains from their free ends
  // first, then the cycles, closed.
  void WalkChains(bool append, ContourWorkspace* workspace, ModelContour* contour) const;
  // ExtractSelected of the selected groups but the separate ones, then of
  // each selected separate group on its own (ContourOptions::separate_groups).
  void ExtractWithSeparate(const RefractiveCamera& camera,
                           const std::vector<Eigen::Vector3d>& vertices_in_world,
                           const ContourOptions& options, ContourWorkspace* workspace,
                           ModelContour* contour) const;
  // Skins the model with `rig` at `params` into the workspace (checks both).
  void SkinInto(const FishRig& rig, const std::vector<double>& params, const ContourOptions& options,
                ContourWorkspace* workspace) const;
  void ComputeJacobian(const FishRig& rig, const std::vector<double>& params,
                       const RefractiveCamera& camera, const ContourOptions& options,
                       ContourWorkspace* workspace, ModelContour* contour) const;

  int num_vertices_ = 0;
  std::vector<Eigen::Vector3i> triangles_;        // all groups, group after group
  std::vector<Edge> edges_;                       // all groups, group after group
  std::vector<int> group_vertices_;               // vertices used by each group
  // Every triangle that uses edge e (all of them, also beyond two), and the
  // way its vertex order runs along the edge: +1 from vertex_a to vertex_b,
  // -1 back. edge_uses_[edge_use_begin_[e] .. edge_use_begin_[e + 1]).
  struct EdgeUse {
    int triangle;
    int direction;
  };
  std::vector<int> edge_use_begin_;
  std::vector<EdgeUse> edge_uses_;
  std::vector<Group> groups_;
  int num_non_manifold_edges_ = 0;
};

}  // namespace fishmocap
