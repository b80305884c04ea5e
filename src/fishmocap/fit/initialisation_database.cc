#include "fishmocap/fit/initialisation_database.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "fishmocap/fit/nearest_neighbour_index.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr double kDegrees = M_PI / 180.0;

// The fish's forward axis in the world at a yaw and pitch (fish_rig.h).
Eigen::Vector3d ForwardAxis(double yaw, double pitch) {
  return {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
}

struct Entry {
  double yaw, pitch, bend;
};

}  // namespace

void InitialisationDatabaseOptions::Check() const {
  FISHMOCAP_CHECK(yaw_step_deg > 0 && pitch_step_deg > 0)
      << "initialisation database: the yaw and pitch steps must be > 0 degrees";
  FISHMOCAP_CHECK(pitch_limit_deg >= 0 && pitch_limit_deg < 90)
      << "initialisation database: the pitch limit must be in [0, 90) degrees, got " << pitch_limit_deg;
  FISHMOCAP_CHECK(!bend_values.empty()) << "initialisation database: at least one bend value";
  for (double bend : bend_values) FISHMOCAP_CHECK(std::isfinite(bend)) << "initialisation database: bend " << bend;
  FISHMOCAP_CHECK(contour_spacing_px > 0) << "initialisation database: the contour spacing must be > 0 px";
  FISHMOCAP_CHECK(num_directions >= 8 && num_directions % 4 == 0)
      << "initialisation database: the number of directions must be a multiple of 4, >= 8, got " << num_directions;
  FISHMOCAP_CHECK(neighbours_per_view >= 1) << "initialisation database: neighbours per view must be >= 1";
  FISHMOCAP_CHECK(num_threads >= 1) << "initialisation database: threads must be >= 1";
}

std::vector<double> InitialisationCandidate::Params(const PoseLayout& layout, const Eigen::Vector3d& root_position,
                                                    const std::vector<double>& defaults) const {
  FISHMOCAP_CHECK_EQ(int(defaults.size()), layout.Size()) << "initialisation candidate: parameter count";
  std::vector<double> params = defaults;
  for (int k = 0; k < 3; ++k) params[PoseLayout::kX + k] = root_position(k);
  params[PoseLayout::kYaw] = yaw;
  params[PoseLayout::kPitch] = pitch;
  for (int k = 0; k < layout.num_bend; ++k) params[PoseLayout::kBend + k] = bend / layout.num_bend;
  return params;
}

bool SilhouetteFeatures(const std::vector<Eigen::Vector2d>& points, int num_directions, double* features) {
  if (points.size() < 3) return false;
  for (int k = 0; k < num_directions; ++k) {
    const double angle = 2.0 * M_PI * k / num_directions;
    const Eigen::Vector2d direction(std::cos(angle), std::sin(angle));
    double support = -std::numeric_limits<double>::infinity();
    for (const Eigen::Vector2d& p : points) support = std::max(support, p.dot(direction));
    features[k] = support;
  }
  // Directions 0, D/4, D/2 and 3D/4 are +u, +v, −u and −v.
  const int quarter = num_directions / 4;
  const Eigen::Vector2d centre(0.5 * (features[0] - features[2 * quarter]),
                               0.5 * (features[quarter] - features[3 * quarter]));
  double mean = 0.0;
  for (int k = 0; k < num_directions; ++k) {
    const double angle = 2.0 * M_PI * k / num_directions;
    features[k] -= centre.dot(Eigen::Vector2d(std::cos(angle), std::sin(angle)));
    mean += features[k] / num_directions;
  }
  if (!(mean > 0.0)) return false;
  for (int k = 0; k < num_directions; ++k) features[k] /= mean;
  return true;
}

struct InitialisationDatabase::Impl {
  InitialisationDatabaseOptions options;
  PoseLayout layout;
  std::vector<const RefractiveCamera*> cameras;
  std::vector<Entry> entries;
  // [camera]: features of every entry (num_directions each; NaN where the
  // camera does not show it), the index over the shown ones, and the entry of
  // each indexed row.
  std::vector<std::vector<double>> features;
  std::vector<std::unique_ptr<NearestNeighbourIndex>> indices;
  std::vector<std::vector<int>> indexed_entries;
};

InitialisationDatabase::InitialisationDatabase(const FishRig& rig, const ContourExtractor& extractor,
                                               std::vector<const RefractiveCamera*> cameras,
                                               const Eigen::Vector3d& reference_position,
                                               const Eigen::Vector3d& scale,
                                               const InitialisationDatabaseOptions& options)
    : impl_(new Impl) {
  options.Check();
  FISHMOCAP_CHECK(!cameras.empty()) << "initialisation database: no camera";
  for (const RefractiveCamera* camera : cameras) FISHMOCAP_CHECK(camera) << "initialisation database: null camera";
  Impl& m = *impl_;
  m.options = options;
  m.layout = rig.layout();
  m.cameras = std::move(cameras);

  const PoseLayout& layout = rig.layout();
  std::vector<double> bends = layout.num_bend > 0 ? options.bend_values : std::vector<double>{0.0};
  std::sort(bends.begin(), bends.end());
  bends.erase(std::unique(bends.begin(), bends.end()), bends.end());
  const int num_yaws = std::max(1, int(std::floor(360.0 / options.yaw_step_deg + 1e-9)));
  const int num_pitches = 1 + int(std::floor(2.0 * options.pitch_limit_deg / options.pitch_step_deg + 1e-9));
  for (double bend : bends) {
    for (int p = 0; p < num_pitches; ++p) {
      for (int y = 0; y < num_yaws; ++y) {
        m.entries.push_back({y * options.yaw_step_deg * kDegrees,
                             (-options.pitch_limit_deg + p * options.pitch_step_deg) * kDegrees, bend});
      }
    }
  }

  std::vector<double> defaults(layout.Size(), 0.0);
  for (int k = 0; k < 3; ++k) defaults[layout.ScaleIndex() + k] = scale(k);
  const int num_cameras = int(m.cameras.size());
  const int dimension = options.num_directions;
  m.features.assign(num_cameras, std::vector<double>(m.entries.size() * dimension));
  ContourOptions contour_options;
  contour_options.max_spacing_px = options.contour_spacing_px;
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, m.entries.size()), [&](const tbb::blocked_range<size_t>& range) {
      ContourWorkspace workspace;
      ModelContour contour;
      std::vector<Eigen::Vector2d> pixels;
      for (size_t e = range.begin(); e != range.end(); ++e) {
        const Entry& entry = m.entries[e];
        const InitialisationCandidate candidate{entry.yaw, entry.pitch, entry.bend};
        const std::vector<double> params = candidate.Params(layout, reference_position, defaults);
        for (int c = 0; c < num_cameras; ++c) {
          extractor.ExtractPosed(rig, params, *m.cameras[c], contour_options, &workspace, &contour);
          pixels.clear();
          for (const ContourSample& sample : contour.samples) pixels.push_back(sample.pixel);
          double* features = m.features[c].data() + e * dimension;
          if (!SilhouetteFeatures(pixels, dimension, features)) {
            std::fill(features, features + dimension, std::numeric_limits<double>::quiet_NaN());
          }
        }
      }
    });
  });

  for (int c = 0; c < num_cameras; ++c) {
    std::vector<double> rows;
    std::vector<int> entries;
    for (size_t e = 0; e < m.entries.size(); ++e) {
      const double* features = m.features[c].data() + e * dimension;
      if (std::isnan(features[0])) continue;
      rows.insert(rows.end(), features, features + dimension);
      entries.push_back(int(e));
    }
    m.indices.push_back(std::make_unique<NearestNeighbourIndex>(dimension, std::move(rows)));
    m.indexed_entries.push_back(std::move(entries));
  }
}

InitialisationDatabase::~InitialisationDatabase() = default;

int InitialisationDatabase::num_entries() const { return int(impl_->entries.size()); }
const PoseLayout& InitialisationDatabase::layout() const { return impl_->layout; }
const std::vector<const RefractiveCamera*>& InitialisationDatabase::cameras() const { return impl_->cameras; }

std::vector<InitialisationCandidate> InitialisationDatabase::Query(
    const std::vector<std::vector<Eigen::Vector2d>>& observed, int max_candidates, double min_separation) const {
  const Impl& m = *impl_;
  FISHMOCAP_CHECK_EQ(observed.size(), m.cameras.size()) << "initialisation database query: one point list per camera";
  const int dimension = m.options.num_directions;
  const int num_cameras = int(m.cameras.size());
  std::vector<std::vector<double>> query(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    query[c].resize(dimension);
    if (!SilhouetteFeatures(observed[c], dimension, query[c].data())) query[c].clear();
  }

  // Entries near the observation in any showing view.
  std::vector<int> found;
  std::vector<int> rows(m.options.neighbours_per_view);
  std::vector<double> squared_distances(m.options.neighbours_per_view);
  for (int c = 0; c < num_cameras; ++c) {
    if (query[c].empty()) continue;
    const int count = m.indices[c]->Search(query[c].data(), m.options.neighbours_per_view, rows.data(),
                                           squared_distances.data());
    for (int i = 0; i < count; ++i) found.push_back(m.indexed_entries[c][rows[i]]);
  }
  std::sort(found.begin(), found.end());
  found.erase(std::unique(found.begin(), found.end()), found.end());

  std::vector<InitialisationCandidate> ranked;
  for (int e : found) {
    double distance = 0.0;
    for (int c = 0; c < num_cameras; ++c) {
      if (query[c].empty()) continue;
      const double* features = m.features[c].data() + size_t(e) * dimension;
      if (std::isnan(features[0])) {
        distance = std::numeric_limits<double>::infinity();
        break;
      }
      for (int k = 0; k < dimension; ++k) distance += (features[k] - query[c][k]) * (features[k] - query[c][k]);
    }
    if (std::isfinite(distance)) ranked.push_back({m.entries[e].yaw, m.entries[e].pitch, m.entries[e].bend, distance});
  }
  std::sort(ranked.begin(), ranked.end(), [](const InitialisationCandidate& a, const InitialisationCandidate& b) {
    return a.feature_distance < b.feature_distance;
  });

  std::vector<InitialisationCandidate> selected;
  for (const InitialisationCandidate& candidate : ranked) {
    if (int(selected.size()) >= max_candidates) break;
    const Eigen::Vector3d forward = ForwardAxis(candidate.yaw, candidate.pitch);
    const bool distinct = std::all_of(selected.begin(), selected.end(), [&](const InitialisationCandidate& other) {
      const double angle = std::acos(std::clamp(forward.dot(ForwardAxis(other.yaw, other.pitch)), -1.0, 1.0));
      return angle > min_separation || std::abs(candidate.bend - other.bend) > min_separation;
    });
    if (distinct) selected.push_back(candidate);
  }
  return selected;
}

FitResult FitFromDatabase(const InitialisationDatabase& database, const std::vector<ViewObservation>& views,
                          const Eigen::Vector3d& root_position, const std::vector<double>& defaults,
                          int max_candidates, double min_separation, FrameFitter* fitter) {
  const std::vector<const RefractiveCamera*>& cameras = database.cameras();
  std::vector<std::vector<Eigen::Vector2d>> observed(cameras.size());
  for (const ViewObservation& view : views) {
    const auto found = std::find(cameras.begin(), cameras.end(), view.camera);
    FISHMOCAP_CHECK(found != cameras.end()) << "initialisation: a view's camera is not in the database";
    observed[found - cameras.begin()] = view.points;
  }
  FitResult best;
  best.rms_px = std::numeric_limits<double>::infinity();
  for (const InitialisationCandidate& candidate : database.Query(observed, max_candidates, min_separation)) {
    // A silhouette hardly tells the head from the tail: also try the fish
    // turned end for end (its curve then bends the other way).
    const InitialisationCandidate reversed{std::fmod(candidate.yaw + M_PI, 2.0 * M_PI), -candidate.pitch,
                                           -candidate.bend, candidate.feature_distance};
    for (const InitialisationCandidate& start : {candidate, reversed}) {
      const FitResult fit = fitter->Fit(views, start.Params(database.layout(), root_position, defaults));
      if (fit.status != FitStatus::kNoSilhouette && fit.rms_px < best.rms_px) best = fit;
    }
  }
  if (best.params.empty()) return best;
  // Once more from the best: the association of the first fit was made far
  // from the solution.
  FitResult refined = fitter->Fit(views, best.params);
  return refined.status != FitStatus::kNoSilhouette && refined.rms_px <= best.rms_px ? refined : best;
}

}  // namespace fishmocap
