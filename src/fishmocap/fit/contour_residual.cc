#include "fishmocap/fit/contour_residual.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "fishmocap/fit/nearest_neighbour_index.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

namespace {
constexpr std::pair<RobustLoss, const char*> kRobustLossNames[] = {
    {RobustLoss::kNone, "none"}, {RobustLoss::kHuber, "huber"}, {RobustLoss::kCauchy, "cauchy"}};
}  // namespace

const char* RobustLossName(RobustLoss loss) {
  for (const auto& [value, name] : kRobustLossNames) {
    if (value == loss) return name;
  }
  return "unknown";
}

std::optional<RobustLoss> FindRobustLoss(std::string_view name) {
  for (const auto& [value, known] : kRobustLossNames) {
    if (name == known) return value;
  }
  return std::nullopt;
}
namespace {

// A segment of the union of the model contours of one view, pixels.
struct Segment {
  int fish;
  int sample_a, sample_b;  // equal for a polyline of one sample
  Eigen::Vector2d a, b;
};

// The nearest point of a segment to q.
struct SegmentPoint {
  double lambda;
  Eigen::Vector2d point;
};

SegmentPoint NearestOnSegment(const Segment& segment, const Eigen::Vector2d& q) {
  const Eigen::Vector2d d = segment.b - segment.a;
  const double length_squared = d.squaredNorm();
  double lambda = 0.0;
  if (length_squared > 0.0) lambda = std::clamp((q - segment.a).dot(d) / length_squared, 0.0, 1.0);
  return {lambda, segment.a + lambda * d};
}

// A uniform grid over the segments of one view: cells list the segments
// whose bounding box overlaps them (compressed rows, rebuilt per evaluation
// into reused buffers).
class SegmentGrid {
 public:
  void Build(const std::vector<Segment>& segments, double cell_px) {
    segments_ = &segments;
    Eigen::Vector2d low = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector2d high = -low;
    for (const Segment& s : segments) {
      low = low.cwiseMin(s.a).cwiseMin(s.b);
      high = high.cwiseMax(s.a).cwiseMax(s.b);
    }
    constexpr int kMaxCells = 128;
    const Eigen::Vector2d extent = high - low;
    cell_ = std::max({cell_px, extent.x() / kMaxCells, extent.y() / kMaxCells});
    origin_ = low;
    nx_ = std::max(1, std::min(kMaxCells, int(extent.x() / cell_) + 1));
    ny_ = std::max(1, std::min(kMaxCells, int(extent.y() / cell_) + 1));
    cell_begin_.assign(nx_ * ny_ + 1, 0);
    // Two passes: count, then fill.
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        for (int c = 0; c < nx_ * ny_; ++c) cell_begin_[c + 1] += cell_begin_[c];
        items_.resize(cell_begin_[nx_ * ny_]);
        fill_.assign(cell_begin_.begin(), cell_begin_.end() - 1);
      }
      for (int i = 0; i < int(segments.size()); ++i) {
        const Segment& s = segments[i];
        const int x0 = CellX(std::min(s.a.x(), s.b.x())), x1 = CellX(std::max(s.a.x(), s.b.x()));
        const int y0 = CellY(std::min(s.a.y(), s.b.y())), y1 = CellY(std::max(s.a.y(), s.b.y()));
        for (int y = y0; y <= y1; ++y) {
          for (int x = x0; x <= x1; ++x) {
            if (pass == 0) {
              ++cell_begin_[y * nx_ + x + 1];
            } else {
              items_[fill_[y * nx_ + x]++] = i;
            }
          }
        }
      }
    }
  }

  // Index of the nearest segment to q (the grid must hold one). Rings of cells around
  // q's (clamped) cell are searched until no unvisited cell can be nearer:
  // a cell r rings away is at least (r − 1) cells away.
  int Nearest(const Eigen::Vector2d& q) const {
    const int cx = CellX(q.x()), cy = CellY(q.y());
    double best = std::numeric_limits<double>::infinity();  // squared distance
    int best_index = -1;
    const int max_ring = std::max(nx_, ny_);
    for (int r = 0; r <= max_ring; ++r) {
      const double ring_distance = std::max(0, r - 1) * cell_;
      if (r > 0 && best <= ring_distance * ring_distance) break;
      for (int y = cy - r; y <= cy + r; ++y) {
        if (y < 0 || y >= ny_) continue;
        const bool full_row = y == cy - r || y == cy + r;
        for (int x = cx - r; x <= cx + r; x += (full_row || r == 0) ? 1 : 2 * r) {
          if (x < 0 || x >= nx_) continue;
          if (best_index >= 0 && SquaredCellDistance(q, x, y) >= best) continue;
          const int cell = y * nx_ + x;
          for (int k = cell_begin_[cell]; k < cell_begin_[cell + 1]; ++k) {
            const Segment& s = (*segments_)[items_[k]];
            const double d = (q - NearestOnSegment(s, q).point).squaredNorm();
            if (d < best || best_index < 0) {
              best = d;
              best_index = items_[k];
            }
          }
        }
      }
    }
    return best_index;
  }

 private:
  // Squared distance from q to cell (x, y).
  double SquaredCellDistance(const Eigen::Vector2d& q, int x, int y) const {
    const double low_x = origin_.x() + x * cell_, low_y = origin_.y() + y * cell_;
    const double dx = std::max({low_x - q.x(), 0.0, q.x() - low_x - cell_});
    const double dy = std::max({low_y - q.y(), 0.0, q.y() - low_y - cell_});
    return dx * dx + dy * dy;
  }
  int CellX(double x) const { return std::clamp(int(std::floor((x - origin_.x()) / cell_)), 0, nx_ - 1); }
  int CellY(double y) const { return std::clamp(int(std::floor((y - origin_.y()) / cell_)), 0, ny_ - 1); }

  const std::vector<Segment>* segments_ = nullptr;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  double cell_ = 1.0;
  int nx_ = 1, ny_ = 1;
  std::vector<int> cell_begin_;
  std::vector<int> fill_;
  std::vector<int> items_;
};

// Even-odd inside test against the closed polylines of a contour's outer
// samples (ModelContour::num_outer_samples): the fish's silhouette. Edges are
// bucketed by bands of rows so that a test crosses only the few edges of its
// band. Build reuses the buffers (no allocation once they have grown).
class SilhouetteTest {
 public:
  void Build(const ModelContour& contour) {
    edges_.clear();
    for (const ContourPolyline& line : contour.polylines) {
      if (!line.closed || line.end - line.begin < 3 || line.end > contour.num_outer_samples) continue;
      for (int s = line.begin; s < line.end; ++s) {
        edges_.push_back({contour.samples[s].pixel, contour.samples[s + 1 < line.end ? s + 1 : line.begin].pixel});
      }
    }
    min_v_ = std::numeric_limits<double>::infinity();
    double max_v = -min_v_;
    for (const Edge& edge : edges_) {
      min_v_ = std::min({min_v_, edge.a.y(), edge.b.y()});
      max_v = std::max({max_v, edge.a.y(), edge.b.y()});
    }
    // Bands of kBandPx rows, fewer and wider for a contour spread over more
    // than kMaxBands of them (a sample far off the image).
    const bool usable = !edges_.empty() && std::isfinite(min_v_) && std::isfinite(max_v);
    band_px_ = usable ? std::max(kBandPx, (max_v - min_v_) / (kMaxBands - 1)) : kBandPx;
    num_bands_ = usable ? int((max_v - min_v_) / band_px_) + 1 : 0;
    band_begin_.assign(size_t(num_bands_) + 1, 0);
    for (const Edge& edge : edges_) {
      for (int k = Band(std::min(edge.a.y(), edge.b.y())); k <= Band(std::max(edge.a.y(), edge.b.y())); ++k) {
        ++band_begin_[size_t(k) + 1];
      }
    }
    for (int k = 0; k < num_bands_; ++k) band_begin_[size_t(k) + 1] += band_begin_[size_t(k)];
    band_edges_.resize(band_begin_.back());
    fill_.assign(band_begin_.begin(), band_begin_.end() - 1);
    for (int e = 0; e < int(edges_.size()); ++e) {
      const Edge& edge = edges_[size_t(e)];
      for (int k = Band(std::min(edge.a.y(), edge.b.y())); k <= Band(std::max(edge.a.y(), edge.b.y())); ++k) {
        band_edges_[fill_[size_t(k)]++] = e;
      }
    }
  }

  bool Inside(const Eigen::Vector2d& p) const {
    if (num_bands_ == 0 || !(p.y() >= min_v_) || !(p.y() < min_v_ + num_bands_ * band_px_)) return false;
    const int k = Band(p.y());
    bool inside = false;
    for (size_t i = band_begin_[size_t(k)]; i < band_begin_[size_t(k) + 1]; ++i) {
      const Edge& edge = edges_[size_t(band_edges_[i])];
      if ((edge.a.y() > p.y()) == (edge.b.y() > p.y())) continue;
      const double u = edge.a.x() + (p.y() - edge.a.y()) * (edge.b.x() - edge.a.x()) / (edge.b.y() - edge.a.y());
      if (u > p.x()) inside = !inside;
    }
    return inside;
  }

 private:
  static constexpr double kBandPx = 4.0;
  static constexpr int kMaxBands = 4096;
  struct Edge {
    Eigen::Vector2d a, b;
  };
  // v within [min_v_, min_v_ + num_bands_ · band_px_].
  int Band(double v) const { return std::min(int((v - min_v_) / band_px_), num_bands_ - 1); }

  std::vector<Edge> edges_;
  double min_v_ = 0.0, band_px_ = kBandPx;
  int num_bands_ = 0;
  std::vector<size_t> band_begin_, fill_;  // CSR of band_edges_ per band
  std::vector<int> band_edges_;
};

// Appends the segments of a fish's contour; with `hidden` (per sample), not
// those whose both ends are hidden, nor single hidden samples.
void AppendSegments(const ModelContour& contour, int fish, const std::vector<uint8_t>* hidden,
                    std::vector<Segment>* segments) {
  auto shown = [&](int a, int b) { return hidden == nullptr || !(*hidden)[size_t(a)] || !(*hidden)[size_t(b)]; };
  for (const ContourPolyline& line : contour.polylines) {
    const int n = line.end - line.begin;
    if (n <= 0) continue;
    if (n == 1) {
      const Eigen::Vector2d& p = contour.samples[line.begin].pixel;
      if (shown(line.begin, line.begin)) segments->push_back({fish, line.begin, line.begin, p, p});
      continue;
    }
    for (int s = line.begin; s + 1 < line.end; ++s) {
      if (shown(s, s + 1))
        segments->push_back({fish, s, s + 1, contour.samples[s].pixel, contour.samples[s + 1].pixel});
    }
    if (line.closed && n > 2 && shown(line.end - 1, line.begin)) {
      segments->push_back(
          {fish, line.end - 1, line.begin, contour.samples[line.end - 1].pixel, contour.samples[line.begin].pixel});
    }
  }
}

// The match of q on a segment (see the header for the choice of normal).
PointMatch MatchOnSegment(const Segment& segment, const Eigen::Vector2d& q) {
  const SegmentPoint nearest = NearestOnSegment(segment, q);
  PointMatch match;
  match.fish = segment.fish;
  match.sample_a = segment.sample_a;
  match.sample_b = segment.sample_b;
  match.lambda = nearest.lambda;
  const Eigen::Vector2d offset = q - nearest.point;
  match.distance = offset.norm();
  const Eigen::Vector2d d = segment.b - segment.a;
  const bool interior = nearest.lambda > 0.0 && nearest.lambda < 1.0;
  if ((interior || match.distance == 0.0) && d.squaredNorm() > 0.0) {
    match.normal = Eigen::Vector2d(-d.y(), d.x()).normalized();
  } else if (match.distance > 0.0) {
    match.normal = offset / match.distance;
  }
  match.residual = match.normal.dot(offset);
  return match;
}

}  // namespace

void ComparatorOptions::Check() const {
  FISHMOCAP_REQUIRE(std::isfinite(loss_scale_px) && loss_scale_px > 0.0)
      << "the loss scale (--loss-scale) must be > 0, got " << loss_scale_px;
  for (double w : view_weights) FISHMOCAP_REQUIRE(std::isfinite(w) && w >= 0.0) << "view weight " << w;
  FISHMOCAP_REQUIRE(std::isfinite(grid_cell_px) && grid_cell_px > 0.0) << "grid_cell_px must be > 0";
  FISHMOCAP_REQUIRE(std::isfinite(symmetric_weight) && symmetric_weight >= 0.0)
      << "the symmetric term's weight (--symmetric) must be >= 0, got " << symmetric_weight;
}

struct ContourResidual::Impl {
  std::vector<FishModelRef> fish;
  ComparatorOptions comparator;
  ContourOptions contour_options;
  Association association;
  std::vector<ViewObservation> views;
  int num_residuals = 0;

  // Reused per evaluation. Views are evaluated in parallel (num_threads), each
  // with buffers of its own.
  struct ViewBuffers {
    ContourOptions options;  // contour_options with the evaluation's `jacobian` (no copy per evaluation)
    ContourWorkspace workspace;
    std::vector<Segment> segments;  // of all fish's contours
    SegmentGrid grid;
    // Several fish: per fish, its silhouette, and per sample whether it lies
    // inside another fish's silhouette (not on the outer contour of their union).
    std::vector<SilhouetteTest> silhouettes;
    std::vector<std::vector<uint8_t>> hidden;
  };
  std::vector<std::unique_ptr<ViewBuffers>> view_buffers;  // [view]
  std::vector<int> first_row;                              // [view]
  tbb::task_arena arena;
  std::vector<std::vector<double>> fish_params;            // per fish
  std::vector<std::vector<ModelContour>> contours;         // [view][fish]
  std::vector<std::vector<PointMatch>> matches;            // [view][point]
  std::vector<std::vector<PointMatch>> symmetric_matches;  // [view][slot]
  // [view]: the observed points; null for a view without any, and until the
  // symmetric term or ModelToObservedMedian needs it.
  std::vector<std::unique_ptr<NearestNeighbourIndex>> observed_indices;
  std::vector<double> model_distances;                // squared, of ModelToObservedMedian
  std::vector<double> curvature_ratios;               // [row], of the last evaluation with Jacobians
  std::vector<double> loss_curvatures;                // [row], likewise
  std::vector<double> scratch_residuals;              // [row], JacobianForRigs' copy of the residuals
  std::vector<std::vector<double>> other_rig_params;  // [fish], JacobianForRigs' params

  // Builds observed_indices[v] if it is missing and view v has points.
  void IndexObserved(int v);

  // Writes residual `row` of a match in view v: r̃ from match.residual, and
  // the Jacobian row sign · sqrt_weight · dr̃/dr · nᵀ((1 − λ) J_a + λ J_b) into
  // the matched fish's block (sign −1: observed to model; +1: model to observed).
  void WriteRow(int v, const PointMatch& match, double sqrt_weight, double sign, int row, double* residuals,
                double* const* jacobians);
  // Several fish: marks the samples of each fish's contours in view v that
  // lie inside another fish's silhouette (ViewBuffers::hidden).
  void HideSamplesInsideOtherFish(int v);
  // Extracts the contours of view v and writes its rows, from first_row[v]
  // on; false when no fish has a contour sample there.
  bool EvaluateView(int v, bool jacobian, double* residuals, double* const* jacobians);
  // The symmetric term of view v (its segments are in view_buffers[v]), from
  // `row` on; returns the next row.
  int SymmetricRows(int v, double sqrt_weight, int row, double* residuals, double* const* jacobians);

  // Robust loss: returns sign(r)·sqrt(ρ(r²)) and writes its derivative by r,
  // and, when the pointers are not null, curvature_ratios()' and
  // loss_curvatures()' entries (both or neither).
  double Robust(double r, double* derivative, double* curvature_ratio = nullptr,
                double* loss_curvature = nullptr) const {
    const double s = r * r;
    const double a = comparator.loss_scale_px;
    // The loss's own curvature d²/dr² ½ρ(r²) = ρ'(s) + 2 s ρ''(s), and
    // whether the solver takes it (within the scale) or the Gauss–Newton
    // one: beyond the scale Huber's is 0 and Cauchy's negative, and a model
    // without curvature there lets steps run off wherever most points lie
    // beyond the scale (a start far from the fish).
    double rho = s, rho_prime = 1.0, curvature = 1.0;
    bool within_scale = true;
    switch (comparator.loss) {
      case RobustLoss::kNone:
        break;
      case RobustLoss::kHuber:
        if (s > a * a) {
          const double root = std::sqrt(s);
          rho = 2.0 * a * root - a * a;
          rho_prime = a / root;
          curvature = 0.0;
          within_scale = false;
        }
        break;
      case RobustLoss::kCauchy: {
        const double t = s / (a * a);
        rho = a * a * std::log1p(t);
        rho_prime = 1.0 / (1.0 + t);
        curvature = (1.0 - t) * rho_prime * rho_prime;
        within_scale = t < 1.0;
        break;
      }
    }
    if (s == 0.0) {
      *derivative = 1.0;
      if (curvature_ratio != nullptr) *curvature_ratio = *loss_curvature = 1.0;
      return 0.0;
    }
    const double robust = std::copysign(std::sqrt(rho), r);
    *derivative = rho_prime * r / robust;
    if (curvature_ratio != nullptr) {
      *loss_curvature = curvature / (*derivative * *derivative);
      *curvature_ratio = within_scale ? std::sqrt(curvature) / *derivative : 1.0;
    }
    return robust;
  }
};

ContourResidual::ContourResidual(std::vector<FishModelRef> fish, const ComparatorOptions& comparator,
                                 const ContourOptions& contour, Association association, int num_threads)
    : impl_(std::make_unique<Impl>()) {
  comparator.Check();
  contour.Check();
  FISHMOCAP_CHECK_GE(num_threads, 1) << "contour residual: threads must be >= 1";
  impl_->arena.initialize(num_threads);
  FISHMOCAP_CHECK(!fish.empty()) << "no fish";
  for (const FishModelRef& f : fish) FISHMOCAP_CHECK(f.rig != nullptr && f.extractor != nullptr) << "null fish model";
  FISHMOCAP_CHECK(comparator.symmetric_weight == 0.0 || association == Association::kPointToSegment)
      << "the symmetric term needs Association::kPointToSegment";
  FISHMOCAP_CHECK(comparator.symmetric_weight == 0.0 || contour.separate_groups.empty())
      << "the symmetric term does not combine with separate (optional) mesh groups";
  impl_->fish = std::move(fish);
  impl_->comparator = comparator;
  impl_->contour_options = contour;
  impl_->association = association;
  impl_->fish_params.resize(impl_->fish.size());
  for (size_t f = 0; f < impl_->fish.size(); ++f) impl_->fish_params[f].resize(impl_->fish[f].rig->layout().Size());
}

ContourResidual::~ContourResidual() = default;

void ContourResidual::SetViews(std::vector<ViewObservation> views) {
  for (const ViewObservation& view : views) FISHMOCAP_CHECK(view.camera != nullptr) << "null camera";
  FISHMOCAP_CHECK(impl_->comparator.view_weights.empty() || impl_->comparator.view_weights.size() == views.size())
      << impl_->comparator.view_weights.size() << " view weights for " << views.size() << " views";
  Impl& m = *impl_;
  m.views = std::move(views);
  const bool symmetric = m.comparator.symmetric_weight > 0.0;
  const size_t num_views = m.views.size();
  m.contours.resize(num_views);
  m.first_row.resize(num_views);
  while (m.view_buffers.size() < num_views) {
    m.view_buffers.push_back(std::make_unique<Impl::ViewBuffers>());
    m.view_buffers.back()->options = m.contour_options;
  }
  int row = 0;
  for (size_t v = 0; v < num_views; ++v) {
    m.first_row[v] = row;
    row += int(m.views[v].points.size()) * (symmetric ? 2 : 1);
  }
  m.num_residuals = row;
  m.curvature_ratios.assign(size_t(row), 1.0);
  m.loss_curvatures.assign(size_t(row), 1.0);
  m.matches.resize(num_views);
  m.symmetric_matches.resize(num_views);
  m.observed_indices.resize(num_views);
  for (size_t v = 0; v < num_views; ++v) {
    m.contours[v].resize(m.fish.size());
    m.matches[v].resize(m.views[v].points.size());
    m.symmetric_matches[v].resize(symmetric ? m.views[v].points.size() : 0);
    m.observed_indices[v].reset();
    if (symmetric) m.IndexObserved(int(v));
  }
}

void ContourResidual::Impl::IndexObserved(int v) {
  if (observed_indices[v] || views[v].points.empty()) return;
  std::vector<double> coordinates;
  coordinates.reserve(2 * views[v].points.size());
  for (const Eigen::Vector2d& q : views[v].points) coordinates.insert(coordinates.end(), {q.x(), q.y()});
  observed_indices[v] = std::make_unique<NearestNeighbourIndex>(2, std::move(coordinates));
}

int ContourResidual::num_fish() const { return int(impl_->fish.size()); }
int ContourResidual::num_views() const { return int(impl_->views.size()); }
int ContourResidual::num_residuals() const { return impl_->num_residuals; }
int ContourResidual::num_params(int fish) const { return impl_->fish.at(fish).rig->layout().Size(); }
const ModelContour& ContourResidual::contour(int view, int fish) const { return impl_->contours.at(view).at(fish); }
const std::vector<double>& ContourResidual::curvature_ratios() const { return impl_->curvature_ratios; }
const std::vector<double>& ContourResidual::loss_curvatures() const { return impl_->loss_curvatures; }
const PointMatch& ContourResidual::match(int view, int point) const { return impl_->matches.at(view).at(point); }
const PointMatch& ContourResidual::symmetric_match(int view, int slot) const {
  return impl_->symmetric_matches.at(view).at(slot);
}

double ContourResidual::ModelToObservedMedian() {
  Impl& m = *impl_;
  m.model_distances.clear();
  for (size_t v = 0; v < m.views.size(); ++v) {
    if (!m.views[v].in_model_median) continue;
    m.IndexObserved(int(v));
    if (!m.observed_indices[v]) continue;
    for (size_t f = 0; f < m.contours[v].size(); ++f) {
      const ModelContour& contour = m.contours[v][f];
      const size_t num_samples = contour.num_outer_samples;
      const size_t stride = MedianSampleStride(num_samples);
      for (size_t i = 0; i < num_samples; i += stride) {
        if (m.fish.size() > 1 && m.view_buffers[v]->hidden[f][i]) continue;
        int nearest = 0;
        double distance_squared = 0.0;
        m.observed_indices[v]->Search(contour.samples[i].pixel.data(), 1, &nearest, &distance_squared);
        m.model_distances.push_back(distance_squared);
      }
    }
  }
  if (m.model_distances.empty()) return std::numeric_limits<double>::infinity();
  const auto middle = m.model_distances.begin() + m.model_distances.size() / 2;
  std::nth_element(m.model_distances.begin(), middle, m.model_distances.end());
  return std::sqrt(*middle);
}

std::vector<std::vector<Eigen::Vector2d>> ContourResidual::UnexplainedPoints(double fraction) const {
  const Impl& m = *impl_;
  std::vector<std::vector<Eigen::Vector2d>> unexplained(m.views.size());
  for (size_t v = 0; v < m.views.size(); ++v) {
    double size = 0.0;
    for (const ModelContour& contour : m.contours[v]) {
      Eigen::AlignedBox2d extent;
      for (int i = 0; i < contour.num_outer_samples; ++i) extent.extend(contour.samples[size_t(i)].pixel);
      if (!extent.isEmpty()) size = std::max(size, extent.diagonal().norm());
    }
    const std::vector<Eigen::Vector2d>& points = m.views[v].points;
    for (size_t i = 0; i < points.size() && i < m.matches[v].size(); ++i) {
      if (m.matches[v][i].distance > fraction * size) unexplained[v].push_back(points[i]);
    }
  }
  return unexplained;
}

void ContourResidual::Impl::WriteRow(int v, const PointMatch& match, double sqrt_weight, double sign, int row,
                                     double* residuals, double* const* jacobians) {
  const Impl& m = *this;
  double robust_derivative = 1.0;
  residuals[row] = sqrt_weight * m.Robust(match.residual, &robust_derivative,
                                          jacobians != nullptr ? &curvature_ratios[size_t(row)] : nullptr,
                                          jacobians != nullptr ? &loss_curvatures[size_t(row)] : nullptr);
  if (jacobians == nullptr) return;
  // The row of every other fish is zero.
  for (int f = 0; f < int(m.fish.size()); ++f) {
    if (f != match.fish && jacobians[f] != nullptr) {
      const int size = m.contours[v][f].num_params;
      std::fill(jacobians[f] + size_t(row) * size, jacobians[f] + size_t(row + 1) * size, 0.0);
    }
  }
  double* jacobian = jacobians[match.fish];
  if (jacobian == nullptr) return;
  const ModelContour& contour = m.contours[v][match.fish];
  const int num_params = contour.num_params;
  const double scale = sign * sqrt_weight * robust_derivative;
  const double* jacobian_a = contour.jacobian.data() + 2 * num_params * match.sample_a;
  const double* jacobian_b = contour.jacobian.data() + 2 * num_params * match.sample_b;
  const double weight_a = scale * (1.0 - match.lambda), weight_b = scale * match.lambda;
  double* out = jacobian + size_t(row) * num_params;
  for (int p = 0; p < num_params; ++p) {
    out[p] = weight_a * (match.normal.x() * jacobian_a[p] + match.normal.y() * jacobian_a[num_params + p]) +
             weight_b * (match.normal.x() * jacobian_b[p] + match.normal.y() * jacobian_b[num_params + p]);
  }
}

int ContourResidual::Impl::SymmetricRows(int v, double sqrt_weight, int row, double* residuals,
                                         double* const* jacobians) {
  Impl& m = *this;
  const std::vector<Segment>& segments = m.view_buffers[v]->segments;
  const std::vector<Eigen::Vector2d>& points = m.views[v].points;
  const int num_slots = int(points.size());
  double total = 0.0;
  for (const Segment& segment : segments) total += (segment.b - segment.a).norm();
  size_t segment_index = 0;
  double segment_start = 0.0;  // arc length at the start of segments[segment_index]
  for (int k = 0; k < num_slots; ++k, ++row) {
    const double arc = (k + 0.5) * total / num_slots;
    double length = (segments[segment_index].b - segments[segment_index].a).norm();
    while (segment_index + 1 < segments.size() && segment_start + length < arc) {
      segment_start += length;
      ++segment_index;
      length = (segments[segment_index].b - segments[segment_index].a).norm();
    }
    const Segment& segment = segments[segment_index];
    PointMatch& match = m.symmetric_matches[v][k];
    match.fish = segment.fish;
    match.sample_a = segment.sample_a;
    match.sample_b = segment.sample_b;
    match.lambda = length > 0.0 ? std::clamp((arc - segment_start) / length, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d p = segment.a + match.lambda * (segment.b - segment.a);
    int nearest = 0;
    double distance_squared = 0.0;
    m.observed_indices[v]->Search(p.data(), 1, &nearest, &distance_squared);
    match.observed = int(nearest);
    const Eigen::Vector2d offset = p - points[nearest];
    match.distance = offset.norm();
    if (match.distance > 0.0) {
      match.normal = offset / match.distance;
    } else if (length > 0.0) {
      const Eigen::Vector2d d = segment.b - segment.a;
      match.normal = Eigen::Vector2d(-d.y(), d.x()) / length;
    }
    match.residual = match.normal.dot(offset);
    WriteRow(v, match, sqrt_weight, 1.0, row, residuals, jacobians);
  }
  return row;
}

void ContourResidual::Impl::HideSamplesInsideOtherFish(int v) {
  ViewBuffers& buffers = *view_buffers[v];
  const std::vector<ModelContour>& view_contours = contours[v];
  const size_t num_fish = fish.size();
  buffers.silhouettes.resize(num_fish);
  buffers.hidden.resize(num_fish);
  for (size_t f = 0; f < num_fish; ++f) buffers.silhouettes[f].Build(view_contours[f]);
  for (size_t f = 0; f < num_fish; ++f) {
    const std::vector<ContourSample>& samples = view_contours[f].samples;
    buffers.hidden[f].assign(samples.size(), 0);
    for (size_t s = 0; s < samples.size(); ++s) {
      for (size_t g = 0; g < num_fish && !buffers.hidden[f][s]; ++g) {
        buffers.hidden[f][s] = g != f && buffers.silhouettes[g].Inside(samples[s].pixel);
      }
    }
  }
}

bool ContourResidual::Impl::EvaluateView(int v, bool jacobian, double* residuals, double* const* jacobians) {
  Impl& m = *this;
  const ViewObservation& view = m.views[v];
  if (view.points.empty()) return true;
  ViewBuffers& buffers = *m.view_buffers[v];
  ContourOptions& options = buffers.options;
  options.jacobian = jacobian;
  std::vector<ModelContour>& contours = m.contours[v];
  buffers.segments.clear();
  const int num_fish = int(m.fish.size());
  for (int f = 0; f < num_fish; ++f) {
    m.fish[f].extractor->ExtractPosed(*m.fish[f].rig, m.fish_params[f], *view.camera, options, &buffers.workspace,
                                      &contours[f]);
  }
  if (num_fish > 1) m.HideSamplesInsideOtherFish(v);
  for (int f = 0; f < num_fish; ++f)
    AppendSegments(contours[f], f, num_fish > 1 ? &buffers.hidden[f] : nullptr, &buffers.segments);
  const double sqrt_weight = m.comparator.view_weights.empty() ? 1.0 : std::sqrt(m.comparator.view_weights[v]);
  if (buffers.segments.empty()) return false;  // no sample of any fish
  if (m.association == Association::kPointToSegment) buffers.grid.Build(buffers.segments, m.comparator.grid_cell_px);
  int row = m.first_row[v];
  for (int i = 0; i < int(view.points.size()); ++i, ++row) {
    const Eigen::Vector2d& q = view.points[i];
    PointMatch& match = m.matches[v][i];
    if (m.association == Association::kPointToSegment) {
      match = MatchOnSegment(buffers.segments[buffers.grid.Nearest(q)], q);
    } else {
      // Brute force over every sample of every fish (eq. 7).
      double best = std::numeric_limits<double>::infinity();
      for (int f = 0; f < num_fish; ++f) {
        const std::vector<ContourSample>& samples = contours[f].samples;
        for (int s = 0; s < int(samples.size()); ++s) {
          if (num_fish > 1 && buffers.hidden[f][size_t(s)]) continue;
          const double d = (q - samples[s].pixel).squaredNorm();
          if (d < best) {
            best = d;
            match.fish = f;
            match.sample_a = match.sample_b = s;
          }
        }
      }
      const Eigen::Vector2d offset = q - contours[match.fish].samples[match.sample_a].pixel;
      match.lambda = 0.0;
      match.distance = offset.norm();
      match.normal = match.distance > 0.0 ? Eigen::Vector2d(offset / match.distance) : Eigen::Vector2d::UnitX();
      match.residual = match.distance;
    }
    m.WriteRow(v, match, sqrt_weight, -1.0, row, residuals, jacobians);
  }
  if (m.comparator.symmetric_weight > 0.0) {
    m.SymmetricRows(v, sqrt_weight * std::sqrt(m.comparator.symmetric_weight), row, residuals, jacobians);
  }
  return true;
}

bool ContourResidual::JacobianForRigs(const std::vector<const FishRig*>& rigs, const double* const* params,
                                      const std::vector<int>& jacobian_params, double* const* jacobians) {
  Impl& m = *impl_;
  const int num_fish = int(m.fish.size());
  FISHMOCAP_CHECK_EQ(int(rigs.size()), num_fish) << "one rig per fish";
  if (m.contour_options.refraction == RefractionMethod::kPaper) return false;
  m.other_rig_params.resize(size_t(num_fish));
  for (int f = 0; f < num_fish; ++f) m.other_rig_params[f].assign(params[f], params[f] + rigs[f]->layout().Size());
  m.scratch_residuals.resize(size_t(num_residuals()));
  // Each view's contours, workspace and rows are its own (as in Evaluate).
  const auto view_jacobian = [&](int v) {
    const ViewObservation& view = m.views[v];
    if (view.points.empty()) return;
    Impl::ViewBuffers& buffers = *m.view_buffers[v];
    ContourOptions options = buffers.options;
    options.jacobian = true;
    options.jacobian_params = jacobian_params;
    for (int f = 0; f < num_fish; ++f) {
      m.fish[f].extractor->ContourJacobian(*rigs[f], m.other_rig_params[f], *view.camera, options, &buffers.workspace,
                                           &m.contours[v][f]);
    }
    const double sqrt_weight = m.comparator.view_weights.empty() ? 1.0 : std::sqrt(m.comparator.view_weights[v]);
    int row = m.first_row[v];
    for (int i = 0; i < int(view.points.size()); ++i, ++row) {
      m.WriteRow(v, m.matches[v][i], sqrt_weight, -1.0, row, m.scratch_residuals.data(), jacobians);
    }
    if (m.comparator.symmetric_weight > 0.0) {
      const double symmetric_weight = sqrt_weight * std::sqrt(m.comparator.symmetric_weight);
      for (int k = 0; k < int(view.points.size()); ++k, ++row) {
        m.WriteRow(v, m.symmetric_matches[v][k], symmetric_weight, 1.0, row, m.scratch_residuals.data(), jacobians);
      }
    }
  };
  const int num_views = int(m.views.size());
  if (m.arena.max_concurrency() == 1 || num_views < 2) {
    for (int v = 0; v < num_views; ++v) view_jacobian(v);
  } else {
    m.arena.execute([&] { tbb::parallel_for(0, num_views, view_jacobian); });
  }
  return true;
}

bool ContourResidual::Evaluate(const double* const* params, double* residuals, double* const* jacobians) {
  Impl& m = *impl_;
  const int num_fish = int(m.fish.size());
  bool any_jacobian = false;
  if (jacobians != nullptr) {
    for (int f = 0; f < num_fish; ++f) any_jacobian = any_jacobian || jacobians[f] != nullptr;
  }
  if (any_jacobian && m.contour_options.refraction == RefractionMethod::kPaper) return false;
  for (int f = 0; f < num_fish; ++f) {
    std::copy(params[f], params[f] + m.fish_params[f].size(), m.fish_params[f].begin());
  }
  const int num_views = int(m.views.size());
  if (m.arena.max_concurrency() == 1 || num_views < 2) {
    for (int v = 0; v < num_views; ++v) {
      if (!m.EvaluateView(v, any_jacobian, residuals, jacobians)) return false;
    }
    return true;
  }
  // Views write disjoint rows and buffers of their own, so the result does
  // not depend on the threads.
  std::atomic<bool> ok{true};
  m.arena.execute([&] {
    tbb::parallel_for(0, num_views, [&](int v) {
      if (!m.EvaluateView(v, any_jacobian, residuals, jacobians)) ok = false;
    });
  });
  return ok;
}

}  // namespace fishmocap
