#include "fishmocap/fit/initialisation_database.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <mutex>

#include "fishmocap/fit/nearest_neighbour_index.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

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
  FISHMOCAP_CHECK(tile_deg >= 0) << "initialisation database: the tile size must be >= 0 degrees, got " << tile_deg;
  FISHMOCAP_CHECK(tiles_per_query >= 1) << "initialisation database: tiles per query must be >= 1";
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
    const double angle = 2.0 * kPi * k / num_directions;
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
    const double angle = 2.0 * kPi * k / num_directions;
    features[k] -= centre.dot(Eigen::Vector2d(std::cos(angle), std::sin(angle)));
    mean += features[k] / num_directions;
  }
  if (!(mean > 0.0)) return false;
  for (int k = 0; k < num_directions; ++k) features[k] /= mean;
  return true;
}

namespace {

std::vector<double> DefaultParams(const PoseLayout& layout, const Eigen::Vector3d& scale) {
  std::vector<double> defaults(layout.Size(), 0.0);
  for (int k = 0; k < 3; ++k) defaults[layout.ScaleIndex() + k] = scale(k);
  return defaults;
}

// The cache file (docs/file-formats.md): a header of what determines the
// grid, then for each camera which entries are rendered and their features.
constexpr char kCacheMagic[8] = {'F', 'M', 'I', 'N', 'I', 'T', 'D', '3'};

std::vector<double> CacheHeader(const InitialisationDatabaseOptions& options, const PoseLayout& layout,
                                size_t num_cameras, size_t num_entries, const Eigen::Vector3d& reference_position,
                                const Eigen::Vector3d& scale) {
  std::vector<double> header = {options.yaw_step_deg,
                                options.pitch_step_deg,
                                options.pitch_limit_deg,
                                options.contour_spacing_px,
                                double(options.num_directions),
                                options.tile_deg,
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

struct InitialisationDatabase::Impl {
  const FishRig& rig;
  const ContourExtractor& extractor;
  std::vector<const RefractiveCamera*> cameras;
  Eigen::Vector3d reference_position;
  std::vector<double> defaults;  // the parameters of every entry other than its orientation and bends
  InitialisationDatabaseOptions options;
  std::filesystem::path cache;
  std::vector<double> cache_header;

  // The grid: entry (b, p, y) of bend b, pitch p and yaw y is
  // entries[(b × num_pitches + p) × num_yaws + y].
  std::vector<Entry> entries;
  int num_bends = 0, num_pitches = 0, num_yaws = 0;
  // Orientations per tile along pitch and yaw, and tiles per bend.
  int pitch_steps = 1, yaw_steps = 1;
  int pitch_tiles = 0, yaw_tiles = 0;

  // Everything below is guarded by `mutex`, except the features of an entry
  // once it is rendered in that camera (written once, before the flag).
  mutable std::mutex mutex;
  // [camera]: features of every entry (num_directions each; NaN where the
  // camera does not show it or it is not rendered) and whether it is rendered.
  std::vector<std::vector<double>> features;
  std::vector<std::vector<char>> rendered;
  // [camera]: the k-d tree over the coarse grid's shown entries (null until
  // the camera's first query), and the entry of each indexed row.
  std::vector<std::unique_ptr<NearestNeighbourIndex>> coarse_indices;
  std::vector<std::vector<int>> coarse_entries;
  int num_rendered = 0, num_rendered_at_write = 0;
  double render_seconds = 0.0, read_seconds = 0.0;

  Impl(const FishRig& rig, const ContourExtractor& extractor) : rig(rig), extractor(extractor) {}

  // The grid of entries (see the top of the header).
  void MakeEntries() {
    std::vector<double> bends = rig.layout().num_bend > 0 ? options.bend_values : std::vector<double>{0.0};
    std::sort(bends.begin(), bends.end());
    bends.erase(std::unique(bends.begin(), bends.end()), bends.end());
    num_bends = int(bends.size());
    num_yaws = std::max(1, int(std::floor(360.0 / options.yaw_step_deg + 1e-9)));
    num_pitches = 1 + int(std::floor(2.0 * options.pitch_limit_deg / options.pitch_step_deg + 1e-9));
    for (double bend : bends) {
      for (int p = 0; p < num_pitches; ++p) {
        for (int y = 0; y < num_yaws; ++y) {
          entries.push_back({Radians(y * options.yaw_step_deg),
                             Radians(-options.pitch_limit_deg + p * options.pitch_step_deg), bend});
        }
      }
    }
    pitch_steps = std::max(1, int(std::floor(options.tile_deg / options.pitch_step_deg + 1e-9)));
    yaw_steps = std::max(1, int(std::floor(options.tile_deg / options.yaw_step_deg + 1e-9)));
    pitch_tiles = (num_pitches + pitch_steps - 1) / pitch_steps;
    yaw_tiles = (num_yaws + yaw_steps - 1) / yaw_steps;
    const size_t values = entries.size() * size_t(options.num_directions);
    features.assign(cameras.size(), std::vector<double>(values, std::numeric_limits<double>::quiet_NaN()));
    rendered.assign(cameras.size(), std::vector<char>(entries.size(), 0));
    coarse_indices.resize(cameras.size());
    coarse_entries.resize(cameras.size());
  }

  int NumTiles() const { return num_bends * pitch_tiles * yaw_tiles; }

  // The entries of tile t (tiles are numbered as entries, by bend, pitch, yaw).
  std::vector<int> TileEntries(int t) const {
    const int b = t / (pitch_tiles * yaw_tiles), tp = t / yaw_tiles % pitch_tiles, ty = t % yaw_tiles;
    std::vector<int> members;
    for (int p = tp * pitch_steps; p < std::min(num_pitches, (tp + 1) * pitch_steps); ++p) {
      for (int y = ty * yaw_steps; y < std::min(num_yaws, (ty + 1) * yaw_steps); ++y) {
        members.push_back((b * num_pitches + p) * num_yaws + y);
      }
    }
    return members;
  }

  // The tile's middle entry, in the coarse grid.
  int MiddleOf(int t) const {
    const int b = t / (pitch_tiles * yaw_tiles), tp = t / yaw_tiles % pitch_tiles, ty = t % yaw_tiles;
    const int p = tp * pitch_steps + (std::min(num_pitches, (tp + 1) * pitch_steps) - tp * pitch_steps) / 2;
    const int y = ty * yaw_steps + (std::min(num_yaws, (ty + 1) * yaw_steps) - ty * yaw_steps) / 2;
    return (b * num_pitches + p) * num_yaws + y;
  }

  // Whether a and b differ by more than `separation` (radians) in the
  // direction of the fish's forward axis or in the bend.
  static bool Distinct(const Entry& a, const Entry& b, double separation) {
    const double dot = ForwardAxis(a.yaw, a.pitch).dot(ForwardAxis(b.yaw, b.pitch));
    return std::acos(std::clamp(dot, -1.0, 1.0)) > separation || std::abs(a.bend - b.bend) > separation;
  }

  int TileOf(int e) const {
    const int b = e / (num_pitches * num_yaws), p = e / num_yaws % num_pitches, y = e % num_yaws;
    return (b * pitch_tiles + p / pitch_steps) * yaw_tiles + y / yaw_steps;
  }

  // Tile t and its 8 neighbours (yaw wraps round, pitch stops at the limits).
  void AddWithNeighbours(int t, std::vector<int>* tiles) const {
    const int b = t / (pitch_tiles * yaw_tiles), tp = t / yaw_tiles % pitch_tiles, ty = t % yaw_tiles;
    for (int dp = -1; dp <= 1; ++dp) {
      if (tp + dp < 0 || tp + dp >= pitch_tiles) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        tiles->push_back((b * pitch_tiles + tp + dp) * yaw_tiles + (ty + dy + yaw_tiles) % yaw_tiles);
      }
    }
  }

  // The features of entry e in cameras[c] for each c of `views`, written to
  // out[c] (num_directions values each; NaN when the camera does not show it).
  void RenderEntry(int e, const std::vector<int>& views, ContourWorkspace* workspace, ModelContour* contour,
                   std::vector<Eigen::Vector2d>* pixels, const std::vector<double*>& out) const {
    ContourOptions contour_options;
    contour_options.max_spacing_px = options.contour_spacing_px;
    contour_options.groups = options.groups;
    const Entry& entry = entries[size_t(e)];
    const InitialisationCandidate candidate{entry.yaw, entry.pitch, entry.bend};
    const std::vector<double> params = candidate.Params(rig.layout(), reference_position, defaults);
    for (int c : views) {
      extractor.ExtractPosed(rig, params, *cameras[size_t(c)], contour_options, workspace, contour);
      pixels->clear();
      for (const ContourSample& sample : contour->samples) pixels->push_back(sample.pixel);
      if (!SilhouetteFeatures(*pixels, options.num_directions, out[size_t(c)])) {
        std::fill(out[size_t(c)], out[size_t(c)] + options.num_directions, std::numeric_limits<double>::quiet_NaN());
      }
    }
  }

  // Renders, in threads, each entry of `wanted` in the cameras of `views`
  // that have not rendered it. Call with the mutex held.
  void Render(const std::vector<int>& wanted, const std::vector<int>& views) {
    std::vector<int> missing;
    for (int e : wanted) {
      for (int c : views) {
        if (!rendered[size_t(c)][size_t(e)]) {
          missing.push_back(e);
          break;
        }
      }
    }
    if (missing.empty()) return;
    Timer timer;
    const int dimension = options.num_directions;
    tbb::task_arena arena(options.num_threads);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, missing.size()), [&](const tbb::blocked_range<size_t>& range) {
        ContourWorkspace workspace;
        ModelContour contour;
        std::vector<Eigen::Vector2d> pixels;
        std::vector<double*> out(cameras.size());
        std::vector<int> to_render;
        for (size_t i = range.begin(); i != range.end(); ++i) {
          const int e = missing[i];
          to_render.clear();
          for (int c : views) {
            if (!rendered[size_t(c)][size_t(e)]) to_render.push_back(c);
            out[size_t(c)] = features[size_t(c)].data() + size_t(e) * dimension;
          }
          RenderEntry(e, to_render, &workspace, &contour, &pixels, out);
        }
      });
    });
    for (int e : missing) {
      for (int c : views) {
        num_rendered += !rendered[size_t(c)][size_t(e)];
        rendered[size_t(c)][size_t(e)] = 1;
      }
    }
    render_seconds += timer.ElapsedSeconds();
  }

  // Renders camera c's coarse grid and indexes it, once. Call with the mutex held.
  void EnsureCoarse(int c) {
    if (coarse_indices[size_t(c)]) return;
    std::vector<int> middles(static_cast<size_t>(NumTiles()));
    for (int t = 0; t < NumTiles(); ++t) middles[size_t(t)] = MiddleOf(t);
    Render(middles, {c});
    const int dimension = options.num_directions;
    std::vector<double> rows;
    std::vector<int> shown;
    for (int e : middles) {
      const double* entry_features = features[size_t(c)].data() + size_t(e) * dimension;
      if (std::isnan(entry_features[0])) continue;
      rows.insert(rows.end(), entry_features, entry_features + dimension);
      shown.push_back(e);
    }
    coarse_indices[size_t(c)] = std::make_unique<NearestNeighbourIndex>(dimension, std::move(rows));
    coarse_entries[size_t(c)] = std::move(shown);
  }

  // Sum over `views` of the squared distances of entry e's features to the
  // query's; infinite when one of them does not show it. The entry must be
  // rendered in those views.
  double FeatureDistance(int e, const std::vector<int>& views, const std::vector<std::vector<double>>& query) const {
    const int dimension = options.num_directions;
    double distance = 0.0;
    for (int c : views) {
      const double* entry_features = features[size_t(c)].data() + size_t(e) * dimension;
      if (std::isnan(entry_features[0])) return std::numeric_limits<double>::infinity();
      for (int k = 0; k < dimension; ++k) {
        distance += (entry_features[k] - query[size_t(c)][k]) * (entry_features[k] - query[size_t(c)][k]);
      }
    }
    return distance;
  }

  // Sum over `views` of the least, over the turned observations of the view
  // (turned[c]), squared distance of entry e's features to theirs; infinite
  // when one of the views does not show it. The entry must be rendered in them.
  double TurnedDistance(int e, const std::vector<int>& views,
                        const std::vector<std::vector<std::vector<double>>>& turned) const {
    const int dimension = options.num_directions;
    double distance = 0.0;
    for (int c : views) {
      const double* entry_features = features[size_t(c)].data() + size_t(e) * dimension;
      if (std::isnan(entry_features[0])) return std::numeric_limits<double>::infinity();
      double least = std::numeric_limits<double>::infinity();
      for (const std::vector<double>& query : turned[size_t(c)]) {
        double squared = 0.0;
        for (int k = 0; k < dimension; ++k) squared += (entry_features[k] - query[k]) * (entry_features[k] - query[k]);
        least = std::min(least, squared);
      }
      distance += least;
    }
    return distance;
  }

  // Reads the cache file when it matches (see the constructor's contract).
  void ReadCache() {
    Timer timer;
    std::ifstream in(cache, std::ios::binary);
    char magic[sizeof(kCacheMagic)] = {};
    std::vector<double> stored_header(cache_header.size());
    if (!(in.read(magic, sizeof(magic)) && std::equal(magic, magic + sizeof(magic), kCacheMagic) &&
          in.read(reinterpret_cast<char*>(stored_header.data()),
                  std::streamsize(cache_header.size() * sizeof(double))) &&
          stored_header == cache_header)) {
      return;
    }
    std::vector<std::vector<double>> stored_features = features;
    std::vector<std::vector<char>> stored_rendered = rendered;
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (!in.read(stored_rendered[c].data(), std::streamsize(stored_rendered[c].size())) ||
          !in.read(reinterpret_cast<char*>(stored_features[c].data()),
                   std::streamsize(stored_features[c].size() * sizeof(double)))) {
        return;
      }
    }
    // Up to 3 rendered entries per camera, rendered again: the model and the
    // cameras must be the same.
    const int dimension = options.num_directions;
    ContourWorkspace workspace;
    ModelContour contour;
    std::vector<Eigen::Vector2d> pixels;
    std::vector<std::vector<double>> again(cameras.size(), std::vector<double>(dimension));
    std::vector<double*> out;
    for (std::vector<double>& values : again) out.push_back(values.data());
    int count = 0;
    for (size_t c = 0; c < cameras.size(); ++c) {
      std::vector<int> shown;
      for (size_t e = 0; e < entries.size(); ++e) {
        if (stored_rendered[c][e]) shown.push_back(int(e));
      }
      count += int(shown.size());
      if (shown.empty()) continue;
      for (size_t i : {size_t(0), shown.size() / 2, shown.size() - 1}) {
        const int e = shown[i];
        RenderEntry(e, {int(c)}, &workspace, &contour, &pixels, out);
        for (int k = 0; k < dimension; ++k) {
          const double stored = stored_features[c][size_t(e) * dimension + k];
          const bool same = std::isnan(stored) ? std::isnan(again[c][k]) : std::abs(stored - again[c][k]) <= 1e-9;
          if (!same) {
            LogInfo("initialisation database: {} was rendered for another model or camera, not read", cache.string());
            return;
          }
        }
      }
    }
    features = std::move(stored_features);
    rendered = std::move(stored_rendered);
    num_rendered = num_rendered_at_write = count;
    read_seconds = timer.ElapsedSeconds();
    LogInfo("initialisation database: read {} rendered entries from {}", count, cache.string());
  }
};

InitialisationDatabase::InitialisationDatabase(const FishRig& rig, const ContourExtractor& extractor,
                                               std::vector<const RefractiveCamera*> cameras,
                                               const Eigen::Vector3d& reference_position, const Eigen::Vector3d& scale,
                                               const InitialisationDatabaseOptions& options,
                                               std::filesystem::path cache)
    : impl_(new Impl(rig, extractor)) {
  options.Check();
  FISHMOCAP_CHECK(!cameras.empty()) << "initialisation database: no camera";
  for (const RefractiveCamera* camera : cameras) FISHMOCAP_CHECK(camera) << "initialisation database: null camera";
  Impl& m = *impl_;
  m.options = options;
  m.cameras = std::move(cameras);
  m.reference_position = reference_position;
  m.defaults = DefaultParams(rig.layout(), scale);
  m.MakeEntries();
  m.cache = std::move(cache);
  if (m.cache.empty()) return;
  m.cache_header = CacheHeader(options, rig.layout(), m.cameras.size(), m.entries.size(), reference_position, scale);
  m.ReadCache();
}

InitialisationDatabase::~InitialisationDatabase() = default;

void InitialisationDatabase::WriteCache() const {
  const Impl& m = *impl_;
  if (m.cache.empty()) return;
  std::lock_guard<std::mutex> lock(m.mutex);
  if (m.num_rendered == m.num_rendered_at_write) return;
  std::error_code error;
  if (m.cache.has_parent_path()) std::filesystem::create_directories(m.cache.parent_path(), error);
  const std::filesystem::path partial = m.cache.string() + ".partial." + std::to_string(::getpid());
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    out.write(kCacheMagic, sizeof(kCacheMagic));
    out.write(reinterpret_cast<const char*>(m.cache_header.data()),
              std::streamsize(m.cache_header.size() * sizeof(double)));
    for (size_t c = 0; c < m.cameras.size(); ++c) {
      out.write(m.rendered[c].data(), std::streamsize(m.rendered[c].size()));
      out.write(reinterpret_cast<const char*>(m.features[c].data()),
                std::streamsize(m.features[c].size() * sizeof(double)));
    }
    if (!out) error = std::make_error_code(std::errc::io_error);
  }
  if (!error) std::filesystem::rename(partial, m.cache, error);
  if (error) {
    std::filesystem::remove(partial, error);
    LogWarning("initialisation database: cannot write the cache {}", m.cache.string());
    return;
  }
  LogInfo("initialisation database: {} rendered entries kept in {}", m.num_rendered, m.cache.string());
  impl_->num_rendered_at_write = m.num_rendered;
}

int InitialisationDatabase::num_entries() const { return int(impl_->entries.size()); }
int InitialisationDatabase::num_rendered() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->num_rendered;
}
double InitialisationDatabase::render_seconds() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->render_seconds;
}
double InitialisationDatabase::read_seconds() const { return impl_->read_seconds; }
const PoseLayout& InitialisationDatabase::layout() const { return impl_->rig.layout(); }
const std::vector<const RefractiveCamera*>& InitialisationDatabase::cameras() const { return impl_->cameras; }

std::vector<InitialisationCandidate> InitialisationDatabase::Query(
    const std::vector<std::vector<Eigen::Vector2d>>& observed, int max_candidates, double min_separation) const {
  Impl& m = *impl_;
  FISHMOCAP_CHECK_EQ(observed.size(), m.cameras.size()) << "initialisation database query: one point list per camera";
  const int dimension = m.options.num_directions;
  std::vector<std::vector<double>> query(m.cameras.size());
  std::vector<int> views;  // the cameras that show the fish
  for (size_t c = 0; c < m.cameras.size(); ++c) {
    query[c].resize(dimension);
    if (SilhouetteFeatures(observed[c], dimension, query[c].data())) views.push_back(int(c));
  }
  if (views.empty()) return {};

  // The coarse search: the tiles whose middle entries are near the
  // observation in any showing view, ranked; the best ones and their
  // neighbours are rendered in the showing views. A middle entry is up to
  // half a tile from the others of its tile; where that offset turns the
  // silhouette in the image (yaw seen from above, pitch from the side) it
  // moves the features more than the rest of the tile does, so each view's
  // observation is also compared turned by up to that much.
  const double half_tile =
      0.5 * std::max(m.yaw_steps * m.options.yaw_step_deg, m.pitch_steps * m.options.pitch_step_deg);
  const double turns_deg[] = {-half_tile, -0.5 * half_tile, 0.0, 0.5 * half_tile, half_tile};
  // turned[c][t]: the features of cameras[c]'s observation turned by turns_deg[t].
  std::vector<std::vector<std::vector<double>>> turned(m.cameras.size());
  std::vector<Eigen::Vector2d> points;
  for (int c : views) {
    for (double turn : turns_deg) {
      const Eigen::Rotation2Dd rotation(Radians(turn));
      points.clear();
      for (const Eigen::Vector2d& p : observed[size_t(c)]) points.push_back(rotation * p);
      std::vector<double> features(dimension);
      if (SilhouetteFeatures(points, dimension, features.data())) turned[size_t(c)].push_back(std::move(features));
    }
  }
  std::vector<int> tiles;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    std::vector<int> middles;
    std::vector<int> rows(m.options.neighbours_per_view);
    std::vector<double> squared_distances(m.options.neighbours_per_view);
    for (int c : views) {
      m.EnsureCoarse(c);
      for (const std::vector<double>& features : turned[size_t(c)]) {
        const int count = m.coarse_indices[size_t(c)]->Search(features.data(), m.options.neighbours_per_view,
                                                              rows.data(), squared_distances.data());
        for (int i = 0; i < count; ++i) middles.push_back(m.coarse_entries[size_t(c)][size_t(rows[size_t(i)])]);
      }
    }
    std::sort(middles.begin(), middles.end());
    middles.erase(std::unique(middles.begin(), middles.end()), middles.end());
    m.Render(middles, views);  // a middle entry found in one view, in the others
    std::vector<std::pair<double, int>> ranked;
    for (int e : middles) {
      const double distance = m.TurnedDistance(e, views, turned);
      if (std::isfinite(distance)) ranked.push_back({distance, m.TileOf(e)});
    }
    std::sort(ranked.begin(), ranked.end());
    // The best tiles_per_query tiles, and after them the best tiles of
    // orientations unlike all before, up to max_candidates unlike ones.
    std::vector<int> unlike;
    for (size_t i = 0; i < ranked.size(); ++i) {
      const int e = m.MiddleOf(ranked[i].second);
      const bool distinct = std::all_of(unlike.begin(), unlike.end(), [&](int other) {
        return m.Distinct(m.entries[size_t(e)], m.entries[size_t(other)], min_separation);
      });
      if (distinct) unlike.push_back(e);
      if (int(i) < m.options.tiles_per_query || distinct) m.AddWithNeighbours(ranked[i].second, &tiles);
      if (int(i) + 1 >= m.options.tiles_per_query && int(unlike.size()) >= max_candidates) break;
    }
    std::sort(tiles.begin(), tiles.end());
    tiles.erase(std::unique(tiles.begin(), tiles.end()), tiles.end());
    std::vector<int> wanted;
    for (int t : tiles) {
      const std::vector<int> members = m.TileEntries(t);
      wanted.insert(wanted.end(), members.begin(), members.end());
    }
    m.Render(wanted, views);
  }

  // Every entry of those tiles, ranked (their features are written once, so
  // they are read without the lock).
  std::vector<InitialisationCandidate> ranked;
  for (int t : tiles) {
    for (int e : m.TileEntries(t)) {
      const double distance = m.FeatureDistance(e, views, query);
      const Entry& entry = m.entries[size_t(e)];
      if (std::isfinite(distance)) ranked.push_back({entry.yaw, entry.pitch, entry.bend, distance});
    }
  }
  std::sort(ranked.begin(), ranked.end(), [](const InitialisationCandidate& a, const InitialisationCandidate& b) {
    return a.feature_distance < b.feature_distance;
  });

  std::vector<InitialisationCandidate> selected;
  for (const InitialisationCandidate& candidate : ranked) {
    if (int(selected.size()) >= max_candidates) break;
    const Entry orientation{candidate.yaw, candidate.pitch, candidate.bend};
    const bool distinct = std::all_of(selected.begin(), selected.end(), [&](const InitialisationCandidate& other) {
      return m.Distinct(orientation, {other.yaw, other.pitch, other.bend}, min_separation);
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
  placing.compute_covariance = false;
  FrameFitter placer(fitter->rig(), fitter->extractor(), placing);
  // Every start is fitted for a few iterations only, without its covariance;
  // the best kFinished of those fits go on to convergence. A start that is
  // far off does not catch up with one that is near in the iterations that
  // remain (the cost of a fit from a wrong orientation stays several times
  // that of the right one's after a few steps).
  constexpr int kScreeningIterations = 8;
  constexpr size_t kFinished = 4;
  FitOptions screening = fitter->options();
  screening.max_iterations = std::min(screening.max_iterations, kScreeningIterations);
  screening.compute_covariance = false;
  FrameFitter screener(fitter->rig(), fitter->extractor(), screening);
  std::vector<std::pair<double, std::vector<double>>> screened;  // total cost, params
  for (const InitialisationCandidate& candidate : database.Query(observed, max_candidates, min_separation)) {
    // A silhouette hardly tells the head from the tail: also try the fish
    // turned end for end (its curve then bends the other way).
    const InitialisationCandidate reversed{std::fmod(candidate.yaw + kPi, 2.0 * kPi), -candidate.pitch, -candidate.bend,
                                           candidate.feature_distance};
    for (const InitialisationCandidate& start : {candidate, reversed}) {
      const std::vector<double> params = start.Params(database.layout(), root_position, defaults);
      std::vector<std::vector<double>> starts = {params};
      if (one_view) {
        const FitResult placed = placer.Fit(views, params);
        if (placed.status != FitStatus::kNoSilhouette) starts.push_back(placed.params);
      }
      for (const std::vector<double>& from : starts) {
        const FitResult fit = screener.Fit(views, from);
        if (fit.status != FitStatus::kNoSilhouette) screened.emplace_back(total_cost(fit), fit.params);
      }
    }
  }
  std::sort(screened.begin(), screened.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  FitResult best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < std::min(kFinished, screened.size()); ++i) {
    const FitResult fit = fitter->Fit(views, screened[i].second);
    if (fit.status != FitStatus::kNoSilhouette && total_cost(fit) < best_cost) {
      best = fit;
      best_cost = total_cost(fit);
    }
  }
  if (best.params.empty()) return best;
  // Once more from the best: the association of the first fit was made far
  // from the solution.
  FitResult refined = fitter->Fit(views, best.params);
  return refined.status != FitStatus::kNoSilhouette && total_cost(refined) <= best_cost ? refined : best;
}

}  // namespace fishmocap
