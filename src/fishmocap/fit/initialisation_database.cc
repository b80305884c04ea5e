#include "fishmocap/fit/initialisation_database.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

#include "fishmocap/fit/nearest_neighbour_index.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

constexpr double kDegrees = M_PI / 180.0;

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

  // The grid of entries (see the top of the header).
  void MakeEntries() {
    std::vector<double> bends = layout.num_bend > 0 ? options.bend_values : std::vector<double>{0.0};
    std::sort(bends.begin(), bends.end());
    bends.erase(std::unique(bends.begin(), bends.end()), bends.end());
    const int num_yaws = std::max(1, int(std::floor(360.0 / options.yaw_step_deg + 1e-9)));
    const int num_pitches = 1 + int(std::floor(2.0 * options.pitch_limit_deg / options.pitch_step_deg + 1e-9));
    for (double bend : bends) {
      for (int p = 0; p < num_pitches; ++p) {
        for (int y = 0; y < num_yaws; ++y) {
          entries.push_back({y * options.yaw_step_deg * kDegrees,
                             (-options.pitch_limit_deg + p * options.pitch_step_deg) * kDegrees, bend});
        }
      }
    }
  }

  // The features of entry e in every camera, written to out[c] (num_directions values each).
  void RenderEntry(const FishRig& rig, const ContourExtractor& extractor, const Eigen::Vector3d& reference_position,
                   const std::vector<double>& defaults, size_t e, ContourWorkspace* workspace, ModelContour* contour,
                   std::vector<Eigen::Vector2d>* pixels, const std::vector<double*>& out) const {
    ContourOptions contour_options;
    contour_options.max_spacing_px = options.contour_spacing_px;
    contour_options.groups = options.groups;
    const Entry& entry = entries[e];
    const InitialisationCandidate candidate{entry.yaw, entry.pitch, entry.bend};
    const std::vector<double> params = candidate.Params(layout, reference_position, defaults);
    for (size_t c = 0; c < cameras.size(); ++c) {
      extractor.ExtractPosed(rig, params, *cameras[c], contour_options, workspace, contour);
      pixels->clear();
      for (const ContourSample& sample : contour->samples) pixels->push_back(sample.pixel);
      if (!SilhouetteFeatures(*pixels, options.num_directions, out[c])) {
        std::fill(out[c], out[c] + options.num_directions, std::numeric_limits<double>::quiet_NaN());
      }
    }
  }

  void BuildIndices() {
    const int dimension = options.num_directions;
    for (size_t c = 0; c < cameras.size(); ++c) {
      std::vector<double> rows;
      std::vector<int> shown;
      for (size_t e = 0; e < entries.size(); ++e) {
        const double* entry_features = features[c].data() + e * dimension;
        if (std::isnan(entry_features[0])) continue;
        rows.insert(rows.end(), entry_features, entry_features + dimension);
        shown.push_back(int(e));
      }
      indices.push_back(std::make_unique<NearestNeighbourIndex>(dimension, std::move(rows)));
      indexed_entries.push_back(std::move(shown));
    }
  }
};

namespace {

std::vector<double> DefaultParams(const PoseLayout& layout, const Eigen::Vector3d& scale) {
  std::vector<double> defaults(layout.Size(), 0.0);
  for (int k = 0; k < 3; ++k) defaults[layout.ScaleIndex() + k] = scale(k);
  return defaults;
}

void CheckArguments(const InitialisationDatabaseOptions& options, const std::vector<const RefractiveCamera*>& cameras) {
  options.Check();
  FISHMOCAP_CHECK(!cameras.empty()) << "initialisation database: no camera";
  for (const RefractiveCamera* camera : cameras) FISHMOCAP_CHECK(camera) << "initialisation database: null camera";
}

// The cache file (docs/file-formats.md): a header of what determines the
// grid, then the features.
constexpr char kCacheMagic[8] = {'F', 'M', 'I', 'N', 'I', 'T', 'D', '2'};

std::vector<double> CacheHeader(const InitialisationDatabaseOptions& options, const PoseLayout& layout,
                                size_t num_cameras, size_t num_entries, const Eigen::Vector3d& reference_position,
                                const Eigen::Vector3d& scale) {
  std::vector<double> header = {options.yaw_step_deg,
                                options.pitch_step_deg,
                                options.pitch_limit_deg,
                                options.contour_spacing_px,
                                double(options.num_directions),
                                double(layout.num_bend),
                                double(layout.num_dorsoventral),
                                double(num_cameras),
                                double(num_entries),
                                reference_position.x(),
                                reference_position.y(),
                                reference_position.z(),
                                scale.x(),
                                scale.y(),
                                scale.z(),
                                double(options.bend_values.size())};
  header.insert(header.end(), options.bend_values.begin(), options.bend_values.end());
  // The group names, each as its length and its characters.
  header.push_back(double(options.groups.size()));
  for (const std::string& group : options.groups) {
    header.push_back(double(group.size()));
    for (unsigned char character : group) header.push_back(character);
  }
  return header;
}

}  // namespace

InitialisationDatabase::InitialisationDatabase(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

InitialisationDatabase::InitialisationDatabase(const FishRig& rig, const ContourExtractor& extractor,
                                               std::vector<const RefractiveCamera*> cameras,
                                               const Eigen::Vector3d& reference_position, const Eigen::Vector3d& scale,
                                               const InitialisationDatabaseOptions& options)
    : impl_(new Impl) {
  CheckArguments(options, cameras);
  Impl& m = *impl_;
  m.options = options;
  m.layout = rig.layout();
  m.cameras = std::move(cameras);
  m.MakeEntries();
  const std::vector<double> defaults = DefaultParams(m.layout, scale);
  const int dimension = options.num_directions;
  m.features.assign(m.cameras.size(), std::vector<double>(m.entries.size() * dimension));
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, m.entries.size()), [&](const tbb::blocked_range<size_t>& range) {
      ContourWorkspace workspace;
      ModelContour contour;
      std::vector<Eigen::Vector2d> pixels;
      std::vector<double*> out(m.cameras.size());
      for (size_t e = range.begin(); e != range.end(); ++e) {
        for (size_t c = 0; c < m.cameras.size(); ++c) out[c] = m.features[c].data() + e * dimension;
        m.RenderEntry(rig, extractor, reference_position, defaults, e, &workspace, &contour, &pixels, out);
      }
    });
  });
  m.BuildIndices();
}

std::unique_ptr<InitialisationDatabase> InitialisationDatabase::BuildOrLoad(
    const FishRig& rig, const ContourExtractor& extractor, std::vector<const RefractiveCamera*> cameras,
    const Eigen::Vector3d& reference_position, const Eigen::Vector3d& scale,
    const InitialisationDatabaseOptions& options, const std::filesystem::path& cache) {
  CheckArguments(options, cameras);
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->layout = rig.layout();
  impl->cameras = cameras;
  impl->MakeEntries();
  const std::vector<double> header =
      CacheHeader(options, impl->layout, cameras.size(), impl->entries.size(), reference_position, scale);
  const int dimension = options.num_directions;
  std::ifstream in(cache, std::ios::binary);
  char magic[sizeof(kCacheMagic)] = {};
  std::vector<double> stored_header(header.size());
  if (in.read(magic, sizeof(magic)) && std::equal(magic, magic + sizeof(magic), kCacheMagic) &&
      in.read(reinterpret_cast<char*>(stored_header.data()), std::streamsize(header.size() * sizeof(double))) &&
      stored_header == header) {
    impl->features.assign(cameras.size(), std::vector<double>(impl->entries.size() * dimension));
    bool complete = true;
    for (std::vector<double>& camera_features : impl->features) {
      complete = complete && bool(in.read(reinterpret_cast<char*>(camera_features.data()),
                                          std::streamsize(camera_features.size() * sizeof(double))));
    }
    // Render 3 entries again: the model and the cameras must be the same.
    const std::vector<double> defaults = DefaultParams(impl->layout, scale);
    ContourWorkspace workspace;
    ModelContour contour;
    std::vector<Eigen::Vector2d> pixels;
    std::vector<std::vector<double>> again(cameras.size(), std::vector<double>(dimension));
    std::vector<double*> out;
    for (std::vector<double>& values : again) out.push_back(values.data());
    for (size_t e : {size_t(0), impl->entries.size() / 3, 2 * impl->entries.size() / 3}) {
      if (!complete) break;
      impl->RenderEntry(rig, extractor, reference_position, defaults, e, &workspace, &contour, &pixels, out);
      for (size_t c = 0; c < cameras.size() && complete; ++c) {
        for (int k = 0; k < dimension; ++k) {
          const double stored = impl->features[c][e * dimension + k];
          const bool same = std::isnan(stored) ? std::isnan(again[c][k]) : std::abs(stored - again[c][k]) <= 1e-9;
          complete = complete && same;
        }
      }
    }
    if (complete) {
      impl->BuildIndices();
      LogInfo("initialisation database: read {} entries from {}", impl->entries.size(), cache.string());
      return std::unique_ptr<InitialisationDatabase>(new InitialisationDatabase(std::move(impl)));
    }
  }
  auto database =
      std::make_unique<InitialisationDatabase>(rig, extractor, std::move(cameras), reference_position, scale, options);
  // Written beside the cache and renamed onto it: a run reading the cache at
  // the same time sees the old file or the new one, never half of one.
  std::error_code error;
  if (cache.has_parent_path()) std::filesystem::create_directories(cache.parent_path(), error);
  const std::filesystem::path partial = cache.string() + ".partial." + std::to_string(::getpid());
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    out.write(kCacheMagic, sizeof(kCacheMagic));
    out.write(reinterpret_cast<const char*>(header.data()), std::streamsize(header.size() * sizeof(double)));
    for (const std::vector<double>& camera_features : database->impl_->features) {
      out.write(reinterpret_cast<const char*>(camera_features.data()),
                std::streamsize(camera_features.size() * sizeof(double)));
    }
    if (!out) error = std::make_error_code(std::errc::io_error);
  }
  if (!error) std::filesystem::rename(partial, cache, error);
  if (error) {
    std::filesystem::remove(partial, error);
    LogWarning("initialisation database: cannot write the cache {}", cache.string());
  } else {
    LogInfo("initialisation database: kept in {}", cache.string());
  }
  return database;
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
    const int count =
        m.indices[c]->Search(query[c].data(), m.options.neighbours_per_view, rows.data(), squared_distances.data());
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
                          const Eigen::Vector3d& root_position, const std::vector<double>& defaults, int max_candidates,
                          double min_separation, FrameFitter* fitter,
                          const std::function<double(const FitResult&)>& motion_cost) {
  auto total_cost = [&](const FitResult& fit) { return fit.final_cost + (motion_cost ? motion_cost(fit) : 0.0); };
  const std::vector<const RefractiveCamera*>& cameras = database.cameras();
  std::vector<std::vector<Eigen::Vector2d>> observed(cameras.size());
  for (const ViewObservation& view : views) {
    const auto found = std::find(cameras.begin(), cameras.end(), view.camera);
    FISHMOCAP_CHECK(found != cameras.end()) << "initialisation: a view's camera is not in the database";
    observed[found - cameras.begin()] = view.points;
  }
  // With one view the start's depth is a guess (the middle of the tank along
  // the ray), and a fit of everything from there may explain the wrong
  // apparent size by turning and bending the fish. So each candidate is also
  // fitted from where a fit of the root alone, its orientation and bends
  // held, places it, and the better of the two is kept (docs/validation.md,
  // "Honest poses").
  const bool one_view = views.size() == 1;
  FitOptions placing = fitter->options();
  placing.fit_yaw = placing.fit_pitch = placing.fit_roll = false;
  placing.fit_bend = placing.fit_dorsoventral = placing.fit_scale = false;
  FrameFitter placer(fitter->rig(), fitter->extractor(), placing);
  FitResult best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const InitialisationCandidate& candidate : database.Query(observed, max_candidates, min_separation)) {
    // A silhouette hardly tells the head from the tail: also try the fish
    // turned end for end (its curve then bends the other way).
    const InitialisationCandidate reversed{std::fmod(candidate.yaw + M_PI, 2.0 * M_PI), -candidate.pitch,
                                           -candidate.bend, candidate.feature_distance};
    for (const InitialisationCandidate& start : {candidate, reversed}) {
      const std::vector<double> params = start.Params(database.layout(), root_position, defaults);
      std::vector<std::vector<double>> starts = {params};
      if (one_view) {
        const FitResult placed = placer.Fit(views, params);
        if (placed.status != FitStatus::kNoSilhouette) starts.push_back(placed.params);
      }
      for (const std::vector<double>& from : starts) {
        const FitResult fit = fitter->Fit(views, from);
        if (fit.status != FitStatus::kNoSilhouette && total_cost(fit) < best_cost) {
          best = fit;
          best_cost = total_cost(fit);
        }
      }
    }
  }
  if (best.params.empty()) return best;
  // Once more from the best: the association of the first fit was made far
  // from the solution.
  FitResult refined = fitter->Fit(views, best.params);
  return refined.status != FitStatus::kNoSilhouette && total_cost(refined) <= best_cost ? refined : best;
}

}  // namespace fishmocap
