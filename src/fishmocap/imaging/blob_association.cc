#include "fishmocap/imaging/blob_association.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "fishmocap/geometry/ray.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The largest blobs of a view whose centroid sees the water take part: this
// many, or max_fish when that is more.
constexpr int kMaxBlobsPerView = 8;
constexpr int kMirrorSamplesAlongRay = 48;
constexpr size_t kMirrorContourRays = 16;  // contour points whose mirror images are followed
// A mirror image is farther along its light path than the fish, so it is
// mostly not larger (IsMirrorImageOf: unless the fish was seen in several
// views); this allows for blob areas changed by noise and partial fins.
constexpr double kMirrorAreaSlack = 1.25;
// Ray spread (in fish lengths) that halves a group's weight (AssociateBlobs).
constexpr double kSpreadScaleLengths = 0.1;

// Parameter where the ray leaves the box (the ray starts inside or on it).
double ExitParameter(const Ray3d& ray, const Eigen::AlignedBox3d& box) {
  double exit = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (std::abs(ray.direction(k)) < 1e-15) continue;
    const double face = ray.direction(k) > 0 ? box.max()(k) : box.min()(k);
    exit = std::min(exit, (face - ray.origin(k)) / ray.direction(k));
  }
  return std::max(0.0, exit);
}

double DistanceToRay(const Eigen::Vector3d& point, const Ray3d& ray) {
  const double along = (point - ray.origin).dot(ray.direction);
  if (along < 0) return (point - ray.origin).norm();
  return (point - ray.At(along)).norm();
}

// Pixels per image side whose rays MirrorFaces tests.
constexpr int kMirrorTestRaysPerSide = 9;

// Pixel where the camera sees a point of the unfolded (mirrored) water space.
std::optional<Eigen::Vector2d> ProjectUnfolded(const RefractiveCamera& camera, const Eigen::Vector3d& point) {
  Eigen::Vector3d direction;
  if (!camera.AirRayDirection(point, RefractionMethod::kExact, &direction)) return std::nullopt;
  const Eigen::Vector3d in_camera = camera.cam_from_world().rotation * direction;
  if (in_camera.z() <= 0) return std::nullopt;
  return camera.pinhole().ProjectDirection(in_camera);
}

// Whether `candidate` lies inside the mirror image of `fish` (a blob of the
// same view): for some mirror plane and some depth along the rays of the
// fish's contour points inside the water, most of the candidate's bounding box
// lies in the bounding box of those points mirrored and projected. Unless
// `any_size`, the candidate must also not be larger than the fish (up to
// kMirrorAreaSlack).
// `faces`: the camera's MirrorFaces.
bool IsMirrorImageOf(const ObservedBlob& candidate, const ObservedBlob& fish, const RefractiveCamera& camera,
                     const Tank& tank, const std::vector<Plane3d>& faces, double tolerance_sizes, bool any_size) {
  if ((!any_size && candidate.area > kMirrorAreaSlack * fish.area) || fish.points.empty()) return false;
  std::vector<Ray3d> rays;
  const size_t step = std::max<size_t>(1, fish.points.size() / kMirrorContourRays);
  for (size_t i = 0; i < fish.points.size(); i += step) {
    Ray3d ray;
    if (camera.BackProject(fish.points[i], RefractionMethod::kExact, &ray) == Visibility::kOk) rays.push_back(ray);
  }
  if (rays.empty()) return false;
  double exit = 0.0;
  for (const Ray3d& ray : rays) exit = std::max(exit, ExitParameter(ray, tank.WaterVolume()));
  const double grow = tolerance_sizes * std::sqrt(static_cast<double>(candidate.area));
  const Eigen::AlignedBox2d target = PixelBox(candidate);
  for (const Plane3d& plane : faces) {
    for (int i = 0; i <= kMirrorSamplesAlongRay; ++i) {
      const double along = exit * i / kMirrorSamplesAlongRay;
      Eigen::AlignedBox2d mirrored;
      for (const Ray3d& ray : rays) {
        const Eigen::Vector3d point = ray.At(along);
        const std::optional<Eigen::Vector2d> pixel =
            ProjectUnfolded(camera, point - 2.0 * plane.SignedDistance(point) * plane.normal);
        if (pixel) mirrored.extend(*pixel);
      }
      if (mirrored.isEmpty()) continue;
      mirrored = Eigen::AlignedBox2d(mirrored.min() - Eigen::Vector2d::Constant(grow),
                                     mirrored.max() + Eigen::Vector2d::Constant(grow));
      // (An empty intersection has negative sizes, whose product can be
      // positive.)
      const Eigen::AlignedBox2d overlap = mirrored.intersection(target);
      if (!overlap.isEmpty() && overlap.volume() >= 0.5 * target.volume()) return true;
    }
  }
  return false;
}

// Whether a view other than `view`, searched in the whole image, would see
// every one of kSamplesAlongRay points on the water part of `ray` and shows
// no blob near any of them (within its box grown by its size).
bool ContradictedByOtherViews(int view, const Ray3d& ray, const std::vector<BlobView>& views,
                              const Eigen::AlignedBox3d& water) {
  constexpr int kSamplesAlongRay = 24;
  const double length = ExitParameter(ray, water);
  for (int other = 0; other < static_cast<int>(views.size()); ++other) {
    if (other == view || !views[other].camera || !views[other].blobs || !views[other].whole_image) continue;
    bool sees_all = true, near_a_blob = false;
    for (int k = 0; k < kSamplesAlongRay && sees_all && !near_a_blob; ++k) {
      Eigen::Vector2d pixel;
      const Eigen::Vector3d point = ray.At(length * (k + 0.5) / kSamplesAlongRay);
      sees_all = views[other].camera->Project(point, RefractionMethod::kExact, &pixel) == Visibility::kOk;
      for (const ObservedBlob& blob : *views[other].blobs) {
        const double grow = std::sqrt(static_cast<double>(blob.area));
        near_a_blob = near_a_blob || (pixel.x() >= blob.min_u - grow && pixel.x() <= blob.max_u + grow &&
                                      pixel.y() >= blob.min_v - grow && pixel.y() <= blob.max_v + grow);
      }
    }
    if (sees_all && !near_a_blob) return true;
  }
  return false;
}

struct Group {
  std::vector<int> blob_of_view;
  Eigen::Vector3d point;
  int num_views = 0;
  int64_t total_area = 0;  // pixels, of its blobs
  double spread = 0.0;     // metres: the largest distance of its rays from `point`
  bool in_water = false;   // `point` inside the water volume
  double score = 0.0;      // total_area weighted by the spread (AssociateBlobs)
};

// One frame's blobs with their centroid rays, and the blobs kept as fish so
// far (AssociateBlobs, step by step).
struct AssociationState {
  AssociationState(const std::vector<BlobView>& views, const Tank& tank, const AssociationOptions& options)
      : views(views), tank(tank), options(options), num_views(static_cast<int>(views.size())) {}
  const ObservedBlob& Blob(int v, int b) const { return (*views[v].blobs)[b]; }

  const std::vector<BlobView>& views;
  const Tank& tank;
  const AssociationOptions& options;
  int num_views;
  // [view][blob]: the centroid ray, for the largest blobs whose centroid sees
  // the water (kMaxBlobsPerView, or max_fish); none for the others.
  std::vector<std::vector<std::optional<Ray3d>>> rays;
  std::vector<std::vector<bool>> clipped;  // [view][blob]: touches the image border
  // [view][blob], used: the blob belongs to a kept fish; confirmed: to one
  // seen in several views, whose blobs the rays identify.
  std::vector<std::vector<bool>> used, confirmed;
  std::vector<std::vector<Plane3d>> faces;  // per view, MirrorFaces
};

// Sets state->rays and state->clipped, and every blob's role to unexplained.
void FindCentroidRays(AssociationState* state, BlobAssociation* result) {
  const std::vector<BlobView>& views = state->views;
  const int num_views = state->num_views;
  result->role.resize(num_views);
  const int blobs_per_view = std::max(kMaxBlobsPerView, state->options.max_fish);
  // Centroid rays; blobs whose centroid sees no water have none.
  state->rays.resize(num_views);
  for (int v = 0; v < num_views; ++v) {
    const int count = views[v].blobs ? static_cast<int>(views[v].blobs->size()) : 0;
    result->role[v].assign(count, BlobRole::kUnexplained);
    state->rays[v].resize(count);
    for (int b = 0, with_rays = 0; b < count && with_rays < blobs_per_view; ++b) {
      Ray3d ray;
      if (views[v].camera &&
          views[v].camera->BackProject(ContourCentroid(state->Blob(v, b)), RefractionMethod::kExact, &ray) ==
              Visibility::kOk) {
        state->rays[v][b] = ray;
        ++with_rays;
      }
    }
  }
  // Blobs that touch the image border.
  state->clipped.resize(num_views);
  for (int v = 0; v < num_views; ++v) {
    for (int b = 0; b < static_cast<int>(state->rays[v].size()); ++b) {
      const ObservedBlob& blob = state->Blob(v, b);
      state->clipped[v].push_back(views[v].camera && (blob.min_u <= 0 || blob.min_v <= 0 ||
                                                      blob.max_u >= views[v].camera->pinhole().width() - 1 ||
                                                      blob.max_v >= views[v].camera->pinhole().height() - 1));
    }
  }
}

// Multi-view groups: every choice of one blob (or none) per view, of at
// least two blobs, whose centroid rays meet within the ray tolerance (plus a
// fish length when a blob is clipped) inside the water grown by the margin;
// in the order of choices, the last view's blob varying fastest.
std::vector<Group> MultiViewGroups(const AssociationState& state) {
  const AssociationOptions& options = state.options;
  const int num_views = state.num_views;
  const double ray_tolerance = options.ray_tolerance_lengths * options.fish_length;
  Eigen::AlignedBox3d grown = state.tank.WaterVolume();
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(options.water_margin_lengths * options.fish_length);
  grown = Eigen::AlignedBox3d(grown.min() - margin, grown.max() + margin);
  std::vector<Group> groups;
  std::vector<int> choice(num_views, -1);
  const auto enumerate = [&](const auto& self, int view) -> void {
    if (view == num_views) {
      std::vector<Ray3d> chosen;
      for (int v = 0; v < num_views; ++v) {
        if (choice[v] >= 0) chosen.push_back(*state.rays[v][choice[v]]);
      }
      if (chosen.size() < 2) return;
      Group group;
      if (!IntersectRaysLeastSquares(chosen.data(), static_cast<int>(chosen.size()), &group.point)) return;
      for (const Ray3d& ray : chosen) group.spread = std::max(group.spread, DistanceToRay(group.point, ray));
      // A blob cut by the image edge has its centroid anywhere up to a body
      // length from the fish's.
      bool any_clipped = false;
      for (int v = 0; v < num_views; ++v) any_clipped = any_clipped || (choice[v] >= 0 && state.clipped[v][choice[v]]);
      const double tolerance = ray_tolerance + (any_clipped ? options.fish_length : 0.0);
      if (group.spread > tolerance || !grown.contains(group.point)) return;
      group.blob_of_view = choice;
      group.num_views = static_cast<int>(chosen.size());
      for (int v = 0; v < num_views; ++v) {
        if (choice[v] >= 0) group.total_area += state.Blob(v, choice[v]).area;
      }
      groups.push_back(group);
      return;
    }
    choice[view] = -1;
    self(self, view + 1);
    for (int b = 0; b < static_cast<int>(state.rays[view].size()); ++b) {
      if (!state.rays[view][b]) continue;
      choice[view] = b;
      self(self, view + 1);
    }
    choice[view] = -1;
  };
  enumerate(enumerate, 0);
  return groups;
}

// Scores the groups and sorts them, best first. Most views first; then
// groups whose rays meet inside the water (those of a mirror image meet
// beyond the face that mirrors it, however large the image is); then the
// largest blobs (noise is smaller than the fish), weighted by how well their
// rays meet: by 1 / (1 + (spread / s)²), with s a tenth of a fish length. The
// centroid rays of one fish's blobs meet within a few hundredths of its
// length (on paper-dataset-1, 99 % within 0.08), whereas a fish's blob and
// its mirror image in another view, which shows the fish from another side
// and can be the larger blob, miss each other by twice the fish's distance
// from the mirroring face.
void RankGroups(const Tank& tank, const AssociationOptions& options, std::vector<Group>* groups) {
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  const double spread_scale = kSpreadScaleLengths * options.fish_length;
  for (Group& group : *groups) {
    group.in_water = water.contains(group.point);
    const double relative = group.spread / spread_scale;
    group.score = static_cast<double>(group.total_area) / (1.0 + relative * relative);
  }
  std::stable_sort(groups->begin(), groups->end(), [](const Group& a, const Group& b) {
    if (a.num_views != b.num_views) return a.num_views > b.num_views;
    if (a.in_water != b.in_water) return a.in_water;
    if (a.score != b.score) return a.score > b.score;
    return a.spread < b.spread;
  });
}

// Whether blob b of view v lies where a kept blob of that view appears
// mirrored. A mirror image of a confirmed blob may be the larger one: it
// can show the fish from another side (broadside where the camera sees the
// fish end-on). Never for a blob that holds a track's fish.
bool MirrorOfKept(const AssociationState& state, int v, int b) {
  const Eigen::AlignedBox2d box = PixelBox(state.Blob(v, b));
  for (const Eigen::Vector2d& pixel : state.views[v].tracked_pixels) {
    if (box.contains(pixel)) return false;  // a track's fish
  }
  for (int k = 0; k < static_cast<int>(state.rays[v].size()); ++k) {
    if (k == b || !state.used[v][k] || !state.rays[v][k]) continue;
    if (IsMirrorImageOf(state.Blob(v, b), state.Blob(v, k), *state.views[v].camera, state.tank, state.faces[v],
                        state.options.mirror_tolerance, state.confirmed[v][k])) {
      return true;
    }
  }
  return false;
}

// Keeps the ranked groups as fish, up to max_fish, marking their blobs used
// and confirmed (state->used, state->confirmed, state->faces start here).
void KeepMultiViewFish(const std::vector<Group>& groups, AssociationState* state, BlobAssociation* result) {
  const int num_views = state->num_views;
  state->used.resize(num_views);
  state->confirmed.resize(num_views);
  for (int v = 0; v < num_views; ++v) {
    state->used[v].assign(state->rays[v].size(), false);
    state->confirmed[v].assign(state->rays[v].size(), false);
  }
  for (const BlobView& view : state->views) state->faces.push_back(MirrorFaces(state->tank, *view.camera));
  for (const Group& group : groups) {
    if (static_cast<int>(result->fish.size()) >= state->options.max_fish) break;
    // Blobs that are free, and not a group of mirror images of kept blobs
    // that meets outside the water: the mirror images of a fish at a wall,
    // seen in several views, have rays that meet just beyond the wall, within the
    // margin (whereas a blob of another fish can lie where a kept blob
    // appears mirrored at some distance, but its group meets in the water).
    bool free = true, mirrored = !group.in_water;
    for (int v = 0; v < num_views; ++v) {
      const int b = group.blob_of_view[v];
      if (b < 0) continue;
      free = free && !state->used[v][b];
      mirrored = mirrored && free && MirrorOfKept(*state, v, b);
    }
    if (!free || mirrored) continue;
    for (int v = 0; v < num_views; ++v) {
      const int b = group.blob_of_view[v];
      if (b >= 0) state->used[v][b] = state->confirmed[v][b] = true;
    }
    result->fish.push_back({group.blob_of_view, group.point, group.num_views});
  }
}

// Of the blobs with rays left free, largest first: mirror images of the kept
// blobs are marked so; the others become single-view fish, up to max_fish,
// unless another view that searched its whole image contradicts them.
void KeepSingleViewFish(AssociationState* state, BlobAssociation* result) {
  struct Candidate {
    int view, blob, area;
  };
  std::vector<Candidate> singles;
  for (int v = 0; v < state->num_views; ++v) {
    for (int b = 0; b < static_cast<int>(state->rays[v].size()); ++b) {
      if (!state->used[v][b] && state->rays[v][b]) singles.push_back({v, b, state->Blob(v, b).area});
    }
  }
  std::stable_sort(singles.begin(), singles.end(), [](const Candidate& a, const Candidate& b) { return a.area > b.area; });
  for (const Candidate& single : singles) {
    if (MirrorOfKept(*state, single.view, single.blob)) {
      result->role[single.view][single.blob] = BlobRole::kMirrorImage;
      continue;
    }
    if (static_cast<int>(result->fish.size()) >= state->options.max_fish) continue;
    if (ContradictedByOtherViews(single.view, *state->rays[single.view][single.blob], state->views,
                                 state->tank.WaterVolume())) {
      continue;
    }
    AssociatedFish fish;
    fish.blob_of_view.assign(state->num_views, -1);
    fish.blob_of_view[single.view] = single.blob;
    fish.num_views = 1;
    state->used[single.view][single.blob] = true;
    result->fish.push_back(fish);
  }
}

// Marks the kept fish's blobs, and lists as alternatives the ranked groups
// inside the water whose blobs are all fish blobs but not a kept fish's
// (nor some of them, with three views or more).
void MarkFishAndAlternatives(const std::vector<Group>& groups, int num_views, BlobAssociation* result) {
  for (const AssociatedFish& fish : result->fish) {
    for (int v = 0; v < num_views; ++v) {
      if (fish.blob_of_view[v] >= 0) result->role[v][fish.blob_of_view[v]] = BlobRole::kFish;
    }
  }
  for (const Group& group : groups) {
    bool of_fish = group.in_water;
    for (int v = 0; v < num_views; ++v) {
      const int b = group.blob_of_view[v];
      of_fish = of_fish && (b < 0 || result->role[v][b] == BlobRole::kFish);
    }
    const auto taken = std::find_if(result->fish.begin(), result->fish.end(), [&](const AssociatedFish& fish) {
      for (int v = 0; v < num_views; ++v) {
        if (group.blob_of_view[v] >= 0 && group.blob_of_view[v] != fish.blob_of_view[v]) return false;
      }
      return true;
    });
    if (of_fish && taken == result->fish.end()) {
      result->alternatives.push_back({group.blob_of_view, group.point, group.num_views});
    }
  }
}

}  // namespace

std::vector<Plane3d> MirrorFaces(const Tank& tank, const RefractiveCamera& camera) {
  const double t = tank.glass_thickness;
  const Eigen::Vector3d size = tank.inner_size;
  const std::vector<Plane3d> all = {{Eigen::Vector3d::UnitZ(), tank.water_level},
                                    {-Eigen::Vector3d::UnitZ(), t},
                                    {-Eigen::Vector3d::UnitX(), t},
                                    {Eigen::Vector3d::UnitX(), size.x() + t},
                                    {-Eigen::Vector3d::UnitY(), t},
                                    {Eigen::Vector3d::UnitY(), size.y() + t}};
  const FlatInterface& interface = camera.interface();
  const double critical_sine = interface.n_air / interface.n_water;
  std::vector<bool> reflects(all.size(), false);
  const PinholeCamera& pinhole = camera.pinhole();
  for (int i = 0; i < kMirrorTestRaysPerSide; ++i) {
    for (int j = 0; j < kMirrorTestRaysPerSide; ++j) {
      const Eigen::Vector2d pixel((pinhole.width() - 1) * i / double(kMirrorTestRaysPerSide - 1),
                                  (pinhole.height() - 1) * j / double(kMirrorTestRaysPerSide - 1));
      Ray3d ray;
      if (camera.BackProject(pixel, RefractionMethod::kExact, &ray) != Visibility::kOk) continue;
      for (size_t p = 0; p < all.size(); ++p) {
        const double cosine = ray.direction.normalized().dot(all[p].normal);
        // The ray must travel towards the face, at a grazing enough angle.
        reflects[p] = reflects[p] || (cosine > 0.0 && std::sqrt(std::max(0.0, 1.0 - cosine * cosine)) > critical_sine);
      }
    }
  }
  std::vector<Plane3d> planes;
  for (size_t p = 0; p < all.size(); ++p) {
    if (reflects[p]) planes.push_back(all[p]);
  }
  return planes;
}


void AssociationOptions::Check() const {
  FISHMOCAP_CHECK(fish_length > 0) << "fish_length must be > 0";
  FISHMOCAP_CHECK(ray_tolerance_lengths > 0 && water_margin_lengths >= 0 && mirror_tolerance > 0);
  FISHMOCAP_CHECK_GE(max_fish, 1) << "max_fish must be >= 1";
}

const char* BlobRoleName(BlobRole role) {
  switch (role) {
    case BlobRole::kFish: return "fish";
    case BlobRole::kMirrorImage: return "mirror";
    case BlobRole::kUnexplained: return "unexplained";
  }
  return "?";
}

BlobAssociation AssociateBlobs(const std::vector<BlobView>& views, const Tank& tank,
                               const AssociationOptions& options) {
  options.Check();
  BlobAssociation result;
  AssociationState state(views, tank, options);
  FindCentroidRays(&state, &result);
  std::vector<Group> groups = MultiViewGroups(state);
  RankGroups(tank, options, &groups);
  KeepMultiViewFish(groups, &state, &result);
  KeepSingleViewFish(&state, &result);
  MarkFishAndAlternatives(groups, state.num_views, &result);
  return result;
}

std::vector<int> HiddenBlobs(const BlobAssociation& association, const std::vector<BlobView>& views,
                             const std::vector<int>& blob_of_view, const Tank& tank,
                             const AssociationOptions& options) {
  options.Check();
  const size_t num_views = views.size();
  std::vector<int> hidden(num_views, -1);
  auto centroid_ray = [&](size_t v, int b, Ray3d* ray) {
    return views[v].camera &&
           views[v].camera->BackProject(ContourCentroid((*views[v].blobs)[b]), RefractionMethod::kExact, ray) == Visibility::kOk;
  };
  std::vector<Ray3d> rays;
  for (size_t v = 0; v < num_views && v < blob_of_view.size(); ++v) {
    Ray3d ray;
    if (blob_of_view[v] >= 0 && centroid_ray(v, blob_of_view[v], &ray)) rays.push_back(ray);
  }
  if (rays.empty()) return hidden;
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(options.water_margin_lengths * options.fish_length);
  const Eigen::AlignedBox3d grown(tank.WaterVolume().min() - margin, tank.WaterVolume().max() + margin);
  for (size_t v = 0; v < num_views; ++v) {
    if ((v < blob_of_view.size() && blob_of_view[v] >= 0) || !views[v].blobs || v >= association.role.size()) continue;
    double best = options.ray_tolerance_lengths * options.fish_length;
    const int num_roles = static_cast<int>(std::min(association.role[v].size(), views[v].blobs->size()));
    for (int b = 0; b < num_roles; ++b) {
      std::vector<Ray3d> chosen = rays;
      chosen.emplace_back();
      Eigen::Vector3d point;
      if (association.role[v][b] != BlobRole::kFish || !centroid_ray(v, b, &chosen.back()) ||
          !IntersectRaysLeastSquares(chosen.data(), static_cast<int>(chosen.size()), &point) || !grown.contains(point)) {
        continue;
      }
      double spread = 0.0;
      for (const Ray3d& ray : chosen) spread = std::max(spread, DistanceToRay(point, ray));
      if (spread <= best) {
        best = spread;
        hidden[v] = b;
      }
    }
  }
  return hidden;
}

}  // namespace fishmocap
