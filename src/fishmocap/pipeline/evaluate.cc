#include "fishmocap/pipeline/evaluate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <tuple>

#include "fishmocap/geometry/ray.h"
#include "fishmocap/io/box_plot.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/assignment.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A folder's params.csv and joints.csv: directly in it, or in its gt/.
std::filesystem::path ResultFile(const std::filesystem::path& dir, const char* name) {
  if (std::filesystem::exists(dir / name)) return dir / name;
  if (std::filesystem::exists(dir / "gt" / name)) return dir / "gt" / name;
  FISHMOCAP_THROW((dir / name).string() << ": no such file");
}

double WrappedDegrees(double a, double b) { return Degrees(std::abs(std::remainder(a - b, 2 * kPi))); }

struct Summary {
  double mean = 0, median = 0, deviation = 0, max = 0;
};
Summary Summarise(std::vector<double> values) {
  Summary s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / values.size();
  s.median = values.size() % 2 ? values[values.size() / 2]
                               : 0.5 * (values[values.size() / 2 - 1] + values[values.size() / 2]);
  double sum = 0;
  for (double v : values) sum += (v - s.mean) * (v - s.mean);
  s.deviation = std::sqrt(sum / values.size());
  s.max = values.back();
  return s;
}

// The posed root positions (metres) of each fish, by frame. Every fish id of
// the rows has an entry, also one without a posed row.
using RootTracks = std::map<int, std::map<int, Eigen::Vector3d>>;
RootTracks PosedRoots(const std::vector<FishFrameParams>& rows) {
  RootTracks tracks;
  for (const FishFrameParams& row : rows) {
    std::map<int, Eigen::Vector3d>& track = tracks[row.fish];
    if (HasTrustedPose(row.status)) track[row.frame] = row.pose.root_position;
  }
  return tracks;
}

// A possible pair of a result fish and a ground-truth fish: the mean root
// distance over their common posed frames, mm, and whether their ids agree.
struct FishPair {
  double cost_mm = 0.0;
  bool same_id = false;
};
// pairs[r][g]: result fish r with ground-truth fish g; nullopt without common
// posed frames.
using PairMatrix = std::vector<std::vector<std::optional<FishPair>>>;

std::optional<FishPair> PairOf(const std::map<int, Eigen::Vector3d>& result, const std::map<int, Eigen::Vector3d>& gt) {
  double sum_mm = 0.0;
  int count = 0;
  for (const auto& [frame, position] : result) {
    const auto truth = gt.find(frame);
    if (truth == gt.end()) continue;
    sum_mm += 1000.0 * (position - truth->second).norm();
    ++count;
  }
  if (count == 0) return std::nullopt;
  return FishPair{sum_mm / count};
}

// How good a matching is: more pairs first, then a smaller total cost, then
// more pairs that keep their id (ties, as between identical tracks).
struct MatchingScore {
  int pairs = 0;
  double cost_mm = 0.0;
  int same_ids = 0;
};
bool Better(const MatchingScore& a, const MatchingScore& b) {
  if (a.pairs != b.pairs) return a.pairs > b.pairs;
  if (std::abs(a.cost_mm - b.cost_mm) > 1e-9) return a.cost_mm < b.cost_mm;
  return a.same_ids > b.same_ids;
}

// The best matching of the rows of `pairs` to its num_columns columns: the
// column of each row, -1 for none. Dynamic programming over the sets of
// columns taken, so num_columns must be small.
std::vector<int> MatchExactly(const PairMatrix& pairs, int num_columns) {
  const int num_rows = static_cast<int>(pairs.size());
  const int num_masks = 1 << num_columns;
  // best[mask]: the best score of the rows so far with the columns in mask
  // taken; chosen[r][mask]: the column row r took to reach it (-1: none).
  std::vector<std::optional<MatchingScore>> best(num_masks);
  best[0] = MatchingScore{};
  std::vector<std::vector<int>> chosen(num_rows, std::vector<int>(num_masks, -1));
  for (int r = 0; r < num_rows; ++r) {
    std::vector<std::optional<MatchingScore>> next(num_masks);
    auto offer = [&](int mask, const MatchingScore& score, int column) {
      if (next[mask] && !Better(score, *next[mask])) return;
      next[mask] = score;
      chosen[r][mask] = column;
    };
    for (int mask = 0; mask < num_masks; ++mask) {
      if (!best[mask]) continue;
      offer(mask, *best[mask], -1);
      for (int c = 0; c < num_columns; ++c) {
        if ((mask & (1 << c)) || !pairs[r][c]) continue;
        MatchingScore score = *best[mask];
        ++score.pairs;
        score.cost_mm += pairs[r][c]->cost_mm;
        score.same_ids += pairs[r][c]->same_id;
        offer(mask | (1 << c), score, c);
      }
    }
    best = std::move(next);
  }
  int mask = 0;
  for (int m = 1; m < num_masks; ++m) {
    if (best[m] && Better(*best[m], *best[mask])) mask = m;
  }
  std::vector<int> column_of_row(num_rows, -1);
  for (int r = num_rows - 1; r >= 0; --r) {
    column_of_row[r] = chosen[r][mask];
    if (column_of_row[r] >= 0) mask ^= (1 << column_of_row[r]);
  }
  return column_of_row;
}

// The greedy matching: the possible pairs by ascending cost, each taken when
// both of its fish are still free.
std::vector<int> MatchGreedily(const PairMatrix& pairs, int num_columns) {
  std::vector<std::tuple<double, bool, int, int>> order;  // cost, ids differ, row, column
  for (int r = 0; r < static_cast<int>(pairs.size()); ++r) {
    for (int c = 0; c < num_columns; ++c) {
      if (pairs[r][c]) order.emplace_back(pairs[r][c]->cost_mm, !pairs[r][c]->same_id, r, c);
    }
  }
  std::sort(order.begin(), order.end());
  std::vector<int> column_of_row(pairs.size(), -1);
  std::vector<bool> taken(num_columns, false);
  for (const auto& [cost_mm, ids_differ, r, c] : order) {
    if (column_of_row[r] >= 0 || taken[c]) continue;
    column_of_row[r] = c;
    taken[c] = true;
  }
  return column_of_row;
}

// The matching of result fish to ground-truth fish (evaluate.h): (result id,
// gt id), by increasing result id.
std::vector<std::pair<int, int>> MatchFish(const RootTracks& result, const RootTracks& gt) {
  std::vector<int> result_ids, gt_ids;
  for (const auto& [fish, track] : result) result_ids.push_back(fish);
  for (const auto& [fish, track] : gt) gt_ids.push_back(fish);
  const int num_result = static_cast<int>(result_ids.size()), num_gt = static_cast<int>(gt_ids.size());
  PairMatrix pairs(num_result, std::vector<std::optional<FishPair>>(num_gt));
  for (int r = 0; r < num_result; ++r) {
    for (int g = 0; g < num_gt; ++g) {
      pairs[r][g] = PairOf(result.at(result_ids[r]), gt.at(gt_ids[g]));
      if (pairs[r][g]) pairs[r][g]->same_id = result_ids[r] == gt_ids[g];
    }
  }
  std::vector<int> gt_of(num_result, -1);
  if (num_gt <= kMaxExactFishMatching) {
    gt_of = MatchExactly(pairs, num_gt);
  } else if (num_result <= kMaxExactFishMatching) {
    PairMatrix transposed(num_gt, std::vector<std::optional<FishPair>>(num_result));
    for (int r = 0; r < num_result; ++r) {
      for (int g = 0; g < num_gt; ++g) transposed[g][r] = pairs[r][g];
    }
    const std::vector<int> result_of = MatchExactly(transposed, num_result);
    for (int g = 0; g < num_gt; ++g) {
      if (result_of[g] >= 0) gt_of[result_of[g]] = g;
    }
  } else {
    gt_of = MatchGreedily(pairs, num_gt);
  }
  std::set<int> matched_gt;
  for (int r = 0; r < num_result; ++r) {
    if (gt_of[r] >= 0) matched_gt.insert(gt_ids[gt_of[r]]);
  }
  std::vector<std::pair<int, int>> matches;
  for (int r = 0; r < num_result; ++r) {
    const int id = result_ids[r];
    if (gt_of[r] >= 0) {
      matches.emplace_back(id, gt_ids[gt_of[r]]);
    } else if (gt.count(id) && !matched_gt.count(id)) {
      matches.emplace_back(id, id);  // left over on both sides: keeps its id
    }
  }
  return matches;
}

// The joints of each (frame, fish), in the order of the file.
using RowKey = std::pair<int, int>;  // frame, fish
using JointsByRow = std::map<RowKey, std::vector<const JointPosition*>>;
JointsByRow GroupJoints(const std::vector<JointPosition>& joints) {
  JointsByRow by_row;
  for (const JointPosition& joint : joints) by_row[{joint.frame, joint.fish}].push_back(&joint);
  return by_row;
}

// The length of each ground-truth fish, mm (evaluate.h): the model's
// FishLength times the fish's scale_x in its first frame, or without a
// model the length of its joint chain in that frame.
std::map<int, double> FishLengthsMm(const std::optional<std::filesystem::path>& model,
                                    const std::vector<FishFrameParams>& gt, const JointsByRow& gt_joints) {
  std::map<int, const FishFrameParams*> first_row;
  for (const FishFrameParams& row : gt) {
    const auto [found, inserted] = first_row.emplace(row.fish, &row);
    if (!inserted && row.frame < found->second->frame) found->second = &row;
  }
  double model_length_mm = 0.0;
  if (model) {
    model_length_mm = 1000.0 * FishLength(ReadGltf(*model));
  }
  std::map<int, double> lengths_mm;
  for (const auto& [fish, row] : first_row) {
    double& length_mm = lengths_mm[fish];
    if (model) {
      length_mm = model_length_mm * row->pose.scale.x();
      continue;
    }
    const auto chain = gt_joints.find({row->frame, fish});
    if (chain == gt_joints.end()) continue;
    for (size_t j = 1; j < chain->second.size(); ++j) {
      length_mm += 1000.0 * (chain->second[j]->position - chain->second[j - 1]->position).norm();
    }
  }
  return lengths_mm;
}

double RootDistanceMm(const FishFrameParams& a, const FishFrameParams& b) {
  return 1000.0 * (a.pose.root_position - b.pose.root_position).norm();
}

// The ray of the camera through a root position: its pixel back-projected
// (exact refraction); nullopt when it has no pixel.
std::optional<Ray3d> ViewingRay(const RefractiveCamera& camera, const Eigen::Vector3d& root) {
  Eigen::Vector2d pixel;
  Ray3d ray;
  if (camera.Project(root, RefractionMethod::kExact, &pixel) != Visibility::kOk ||
      camera.BackProject(pixel, RefractionMethod::kExact, &ray) != Visibility::kOk) {
    return std::nullopt;
  }
  return ray;
}

// The matching distance of a gt row from a candidate, mm (evaluate.h): from
// the candidate's viewing ray when it has one, else from its root.
double MatchingDistanceMm(const FishFrameParams& truth, const FishFrameParams& candidate,
                          const std::optional<Ray3d>& ray) {
  if (!ray) return RootDistanceMm(truth, candidate);
  const Eigen::Vector3d from_origin = truth.pose.root_position - ray->origin;
  return 1000.0 * (from_origin - std::max(0.0, from_origin.dot(ray->direction)) * ray->direction).norm();
}

// What the tracking figures need besides the rows: the result's joints, each
// gt fish's gate, and the scene's first camera and water volume when there is
// a scene.
struct TrackingContext {
  JointsByRow fitted_joints;
  std::map<int, double> gate_mm;  // by gt fish id
  std::optional<RefractiveCamera> camera;
  std::optional<Eigen::AlignedBox3d> water;
};

// Adds the head and pitch errors of a ground-truth row and its matched result
// row (evaluate.h).
// `ray`: the row's viewing ray where its position is open along it.
void AddPairErrors(const FishFrameParams& truth, const FishFrameParams& row, const std::optional<Ray3d>& ray,
                   const TrackingContext& context, EvaluationResult* result) {
  const Eigen::Vector3d &truth_head = truth.pose.root_position, &head = row.pose.root_position;
  result->frame_pitch_deg.push_back(WrappedDegrees(row.pose.pitch, truth.pose.pitch));
  result->head_mm.push_back(MatchingDistanceMm(truth, row, ray));
  if (!context.camera) return;
  Eigen::Vector2d truth_pixel, pixel;
  if (context.camera->Project(truth_head, RefractionMethod::kExact, &truth_pixel) == Visibility::kOk &&
      context.camera->Project(head, RefractionMethod::kExact, &pixel) == Visibility::kOk) {
    result->head_px.push_back((pixel - truth_pixel).norm());
  }
}

// The per-frame matching and its figures (evaluate.h).
void AddTrackingFigures(const std::vector<FishFrameParams>& gt, const std::vector<FishFrameParams>& fitted,
                        const TrackingContext& context, EvaluationResult* result) {
  std::map<int, std::vector<const FishFrameParams*>> gt_by_frame, candidates_by_frame;
  for (const FishFrameParams& row : gt) gt_by_frame[row.frame].push_back(&row);
  for (const FishFrameParams& row : fitted) {
    if (HasTrustedPose(row.status) || row.status == TrackStatus::kUncertain) candidates_by_frame[row.frame].push_back(&row);
  }
  std::map<int, int> previous;    // gt fish -> result fish, the pairs of the previous frame
  std::map<int, int> last_match;  // gt fish -> result fish of its last pair
  for (const auto& frame_truths : gt_by_frame) {
    const int frame = frame_truths.first;  // (a lambda may not capture a structured binding)
    const std::vector<const FishFrameParams*>& truths = frame_truths.second;
    static const std::vector<const FishFrameParams*> kNone;
    const auto found = candidates_by_frame.find(frame);
    const std::vector<const FishFrameParams*>& candidates = found == candidates_by_frame.end() ? kNone : found->second;
    const int num_truths = static_cast<int>(truths.size()), num_candidates = static_cast<int>(candidates.size());
    std::vector<std::optional<Ray3d>> rays(num_candidates);  // of the uncertain candidates
    for (int c = 0; c < num_candidates; ++c) {
      if (context.camera && (candidates[c]->status == TrackStatus::kUncertain || candidates[c]->status == TrackStatus::kDepthUncertain)) {
        rays[c] = ViewingRay(*context.camera, candidates[c]->pose.root_position);
      }
    }
    auto distance_mm = [&](int t, int c) { return MatchingDistanceMm(*truths[t], *candidates[c], rays[c]); };
    auto within_gate = [&](int t, int c) { return distance_mm(t, c) <= context.gate_mm.at(truths[t]->fish); };
    std::vector<int> candidate_of(num_truths, -1);
    std::vector<bool> taken(num_candidates, false);
    for (int t = 0; t < num_truths; ++t) {  // the previous frame's pairs that stay within the gate
      const auto pair = previous.find(truths[t]->fish);
      if (pair == previous.end()) continue;
      for (int c = 0; c < num_candidates; ++c) {
        if (candidates[c]->fish != pair->second || !within_gate(t, c)) continue;
        candidate_of[t] = c;
        taken[c] = true;
        break;
      }
    }
    std::vector<int> free_truths, free_candidates;
    for (int t = 0; t < num_truths; ++t) {
      if (candidate_of[t] < 0) free_truths.push_back(t);
    }
    for (int c = 0; c < num_candidates; ++c) {
      if (!taken[c]) free_candidates.push_back(c);
    }
    std::vector<std::vector<double>> cost(free_truths.size(), std::vector<double>(free_candidates.size()));
    for (size_t i = 0; i < free_truths.size(); ++i) {
      for (size_t j = 0; j < free_candidates.size(); ++j) {
        cost[i][j] = within_gate(free_truths[i], free_candidates[j]) ? distance_mm(free_truths[i], free_candidates[j])
                                                                     : std::numeric_limits<double>::infinity();
      }
    }
    const std::vector<int> assigned = OptimalAssignment(cost);
    for (size_t i = 0; i < free_truths.size(); ++i) {
      if (assigned[i] < 0) continue;
      candidate_of[free_truths[i]] = free_candidates[assigned[i]];
      taken[free_candidates[assigned[i]]] = true;
    }
    std::map<int, int> current;
    bool some_truth_without_match = false;
    for (int t = 0; t < num_truths; ++t) {
      if (candidate_of[t] < 0) {
        some_truth_without_match = true;
        continue;
      }
      const FishFrameParams& row = *candidates[candidate_of[t]];
      const int fish = truths[t]->fish;
      const auto last = last_match.find(fish);
      result->num_id_switches += last != last_match.end() && last->second != row.fish;
      last_match[fish] = current[fish] = row.fish;
      ++result->num_matched;
      result->num_fitted += HasTrustedPose(row.status);
      AddPairErrors(*truths[t], row, rays[candidate_of[t]], context, result);
    }
    int duplicates = 0;
    for (int c = 0; c < num_candidates; ++c) {
      if (taken[c]) continue;
      for (int t = 0; t < num_truths; ++t) {
        if (candidate_of[t] < 0 || !within_gate(t, c)) continue;
        ++duplicates;
        break;
      }
    }
    result->num_duplicate_rows += duplicates;
    result->num_duplicate_frames_with_a_miss += duplicates > 0 && some_truth_without_match;
    previous = std::move(current);
  }
  if (!context.water) return;
  for (const FishFrameParams& row : fitted) {
    if (!HasTrustedPose(row.status)) continue;
    const auto joints = context.fitted_joints.find({row.frame, row.fish});
    if (joints == context.fitted_joints.end()) continue;
    result->num_rows_out_of_water +=
        std::any_of(joints->second.begin(), joints->second.end(),
                    [&](const JointPosition* joint) { return !context.water->contains(joint->position); });
  }
}

// One line of an error table: mean, median, standard deviation and maximum.
void PrintSummaryRow(const char* name, const std::vector<double>& values, std::ostream& out) {
  char line[256];
  const Summary s = Summarise(values);
  std::snprintf(line, sizeof(line), "  %-16s %10.3f %10.3f %10.3f %10.3f\n", name, s.mean, s.median, s.deviation,
                s.max);
  out << line;
}

// The tracking figures of a result (evaluate.h), after its error table.
void PrintTrackingFigures(const EvaluationResult& result, std::ostream& out) {
  char line[256];
  double shortest_mm = 0.0, longest_mm = 0.0;
  if (!result.fish_length_mm.empty()) {
    const auto [shortest, longest] =
        std::minmax_element(result.fish_length_mm.begin(), result.fish_length_mm.end(),
                            [](const auto& a, const auto& b) { return a.second < b.second; });
    shortest_mm = shortest->second;
    longest_mm = longest->second;
  }
  std::snprintf(line, sizeof(line),
                "  per-frame matching, gated at half a fish length (%.1f to "
                "%.1f mm, from the %s):\n",
                shortest_mm, longest_mm, result.fish_length_from_model ? "model" : "joint chains");
  out << line;
  const double per_cent = result.num_gt > 0 ? 100.0 / result.num_gt : 0.0;
  std::snprintf(line, sizeof(line),
                "    gt rows matched: %d of %d (%.1f %%); fitted (a trusted "
                "pose): %d (%.1f %%)\n",
                result.num_matched, result.num_gt, per_cent * result.num_matched, result.num_fitted,
                per_cent * result.num_fitted);
  out << line;
  std::snprintf(line, sizeof(line), "    identity switches: %d (%.3f per 1000 gt rows)\n", result.num_id_switches,
                10.0 * per_cent * result.num_id_switches);
  out << line;
  out << "    duplicate tracks: " << result.num_duplicate_rows
      << " rows; frames with one while a gt fish had no match: " << result.num_duplicate_frames_with_a_miss << "\n";
  if (result.has_scene) {
    out << "    rows with a joint outside the water: " << result.num_rows_out_of_water << "\n";
  } else {
    out << "    no scene.json in or above the ground-truth folder: no head "
           "pixels, no water check\n";
  }
  PrintSummaryRow("head (mm)", result.head_mm, out);
  if (result.has_scene) PrintSummaryRow("head (px)", result.head_px, out);
  PrintSummaryRow("pitch (deg)", result.frame_pitch_deg, out);
}

}  // namespace

EvaluationResult Evaluate(const std::filesystem::path& gt_dir, const std::filesystem::path& result_dir) {
  EvaluationResult result;
  result.label = std::filesystem::absolute(result_dir).lexically_normal().filename().string();
  if (result.label.empty()) result.label = std::filesystem::absolute(result_dir).parent_path().filename().string();
  const std::vector<FishFrameParams> gt = ReadParamsCsv(ResultFile(gt_dir, "params.csv"));
  const std::vector<FishFrameParams> fitted = ReadParamsCsv(ResultFile(result_dir, "params.csv"));
  const std::vector<JointPosition> gt_joints = ReadJointsCsv(ResultFile(gt_dir, "joints.csv"));
  const std::vector<JointPosition> fitted_joints = ReadJointsCsv(ResultFile(result_dir, "joints.csv"));
  const RootTracks fitted_roots = PosedRoots(fitted), gt_roots = PosedRoots(gt);
  result.num_result_fish = static_cast<int>(fitted_roots.size());
  result.num_gt_fish = static_cast<int>(gt_roots.size());
  result.fish_matches = MatchFish(fitted_roots, gt_roots);
  const std::map<int, int> gt_fish_of(result.fish_matches.begin(), result.fish_matches.end());
  // The result's rows and joints are keyed by their matched ground-truth fish.
  using Key = std::pair<int, int>;  // frame, ground-truth fish
  std::map<Key, const FishFrameParams*> by_key;
  for (const FishFrameParams& row : fitted) {
    result.num_lost +=
        !HasTrustedPose(row.status) && row.status != TrackStatus::kUncertain && row.status != TrackStatus::kAmbiguous;
    result.num_ambiguous += row.status == TrackStatus::kAmbiguous;
    result.num_uncertain += row.status == TrackStatus::kUncertain;
    result.num_depth_uncertain += row.status == TrackStatus::kDepthUncertain;
    const auto match = gt_fish_of.find(row.fish);
    if (match != gt_fish_of.end()) {
      by_key[{row.frame, match->second}] = &row;
    } else {
      result.num_unmatched_rows += HasTrustedPose(row.status);
    }
  }
  std::map<Key, std::map<std::string, Eigen::Vector3d>> fitted_joint_map;
  for (const JointPosition& joint : fitted_joints) {
    const auto match = gt_fish_of.find(joint.fish);
    if (match != gt_fish_of.end()) fitted_joint_map[{joint.frame, match->second}][joint.joint] = joint.position;
  }
  const JointsByRow gt_joint_map = GroupJoints(gt_joints);
  TrackingContext context;
  context.fitted_joints = GroupJoints(fitted_joints);
  for (const FishFrameParams& truth : gt) {
    ++result.num_gt;
    const auto found = by_key.find({truth.frame, truth.fish});
    if (found == by_key.end()) {
      ++result.num_missing;
      continue;
    }
    const FishFrameParams& row = *found->second;
    if (!HasTrustedPose(row.status)) continue;
    const Eigen::Vector3d offset_mm = 1000.0 * (row.pose.root_position - truth.pose.root_position);
    const double signed_errors[5] = {offset_mm.x() * 1e-3, offset_mm.y() * 1e-3, offset_mm.z() * 1e-3,
                                     std::remainder(row.pose.yaw - truth.pose.yaw, 2.0 * kPi),
                                     std::remainder(row.pose.pitch - truth.pose.pitch, 2.0 * kPi)};
    const double sigmas[5] = {row.sigma.position.x(), row.sigma.position.y(), row.sigma.position.z(), row.sigma.yaw,
                              row.sigma.pitch};
    for (int axis = 0; axis < 5; ++axis) {
      if (!(std::isfinite(sigmas[axis]) && sigmas[axis] > 0.0)) continue;  // unknown, or held fixed
      ++result.num_with_sigma[axis];
      result.num_within_two_sigma[axis] += std::abs(signed_errors[axis]) <= 2.0 * sigmas[axis];
    }
    if (!HasDeterminedPose(row.status)) continue;  // depth_uncertain: its σ checked, its errors not
    result.position_offset_mm.push_back(offset_mm);
    result.position_mm.push_back(offset_mm.norm());
    result.num_far_off += offset_mm.norm() > kFarOffMm;
    result.yaw_deg.push_back(WrappedDegrees(row.pose.yaw, truth.pose.yaw));
    result.pitch_deg.push_back(WrappedDegrees(row.pose.pitch, truth.pose.pitch));
    const double bend = std::accumulate(row.pose.bend.begin(), row.pose.bend.end(), 0.0);
    const double true_bend = std::accumulate(truth.pose.bend.begin(), truth.pose.bend.end(), 0.0);
    result.bending_deg.push_back(Degrees(std::abs(bend - true_bend)));
    const auto truth_found = gt_joint_map.find({truth.frame, truth.fish});
    static const std::vector<const JointPosition*> kNoJoints;
    const auto& truth_joints = truth_found == gt_joint_map.end() ? kNoJoints : truth_found->second;
    const auto& fitted_frame = fitted_joint_map[{truth.frame, truth.fish}];
    double sum = 0.0;
    int count = 0;
    for (const JointPosition* joint : truth_joints) {
      const auto other = fitted_frame.find(joint->joint);
      if (other == fitted_frame.end()) continue;
      sum += 1000.0 * (other->second - joint->position).norm();
      ++count;
    }
    if (count > 0) result.joint_mm.push_back(sum / count);
    if (!truth_joints.empty()) {
      const auto tail = fitted_frame.find(truth_joints.back()->joint);
      if (tail != fitted_frame.end()) result.tail_mm.push_back(1000.0 * (tail->second - truth_joints.back()->position).norm());
    }
  }
  const std::optional<std::filesystem::path> model = FindResultModel(gt_dir);
  result.fish_length_mm = FishLengthsMm(model, gt, gt_joint_map);
  result.fish_length_from_model = model.has_value();
  for (const auto& [fish, length_mm] : result.fish_length_mm) context.gate_mm[fish] = 0.5 * length_mm;
  if (const std::optional<std::filesystem::path> scene_path = FindResultScene(gt_dir)) {
    const Scene scene = ReadScene(*scene_path);
    result.has_scene = true;
    context.water = scene.tank.WaterVolume();
    if (!scene.cameras.empty()) context.camera = scene.MakeRefractiveCamera(0);
  }
  AddTrackingFigures(gt, fitted, context, &result);
  return result;
}

PositionBias ComputePositionBias(const EvaluationResult& result) {
  PositionBias bias;
  const std::vector<Eigen::Vector3d>& offsets = result.position_offset_mm;
  if (offsets.empty()) return bias;
  for (const Eigen::Vector3d& offset : offsets) bias.mean_offset_mm += offset;
  bias.mean_offset_mm /= static_cast<double>(offsets.size());
  for (const Eigen::Vector3d& offset : offsets) bias.mean_error_about_it_mm += (offset - bias.mean_offset_mm).norm();
  bias.mean_error_about_it_mm /= static_cast<double>(offsets.size());
  return bias;
}

void PrintEvaluation(const std::vector<EvaluationResult>& results, std::ostream& out) {
  char line[256];
  for (const EvaluationResult& result : results) {
    out << result.label << ": " << result.position_mm.size() << " of " << result.num_gt << " ground-truth rows compared, "
        << result.num_missing << " missing, " << result.num_lost << " lost"
        << (result.num_depth_uncertain > 0 ? ", " + std::to_string(result.num_depth_uncertain) + " depth_uncertain"
                                           : std::string())
        << (result.num_uncertain > 0 ? ", " + std::to_string(result.num_uncertain) + " uncertain" : std::string())
        << (result.num_ambiguous > 0 ? ", " + std::to_string(result.num_ambiguous) + " ambiguous" : std::string()) << "\n";
    const std::vector<std::pair<int, int>>& matches = result.fish_matches;
    const bool one_fish_kept_its_id = result.num_result_fish == 1 && result.num_gt_fish == 1 && matches.size() == 1 &&
                                      matches[0].first == matches[0].second;
    if (result.num_result_fish > 0 && result.num_gt_fish > 0 && !one_fish_kept_its_id) {
      out << "  fish ids matched (result -> gt): " << (matches.empty() ? "none" : "");
      for (size_t i = 0; i < matches.size(); ++i) {
        out << (i ? ", " : "") << matches[i].first << "->" << matches[i].second;
      }
      out << "\n";
    }
    if (result.num_unmatched_rows > 0) {
      out << "  " << result.num_unmatched_rows << " posed rows of unmatched result fish not compared\n";
    }
    std::snprintf(line, sizeof(line), "  %-16s %10s %10s %10s %10s\n", "error", "mean", "median", "std", "max");
    out << line;
    const std::pair<const char*, const std::vector<double>*> rows[] = {
        {"position (mm)", &result.position_mm}, {"yaw (deg)", &result.yaw_deg},
        {"pitch (deg)", &result.pitch_deg},     {"bending (deg)", &result.bending_deg},
        {"joints (mm)", &result.joint_mm},      {"tail (mm)", &result.tail_mm}};
    for (const auto& [name, values] : rows) PrintSummaryRow(name, *values, out);
    const PositionBias bias = ComputePositionBias(result);
    const Eigen::Vector3d& offset = bias.mean_offset_mm;
    std::snprintf(line, sizeof(line),
                  "  mean offset (mm) x %+.3f, y %+.3f, z %+.3f (length %.3f); about it, mean position error %.3f\n",
                  offset.x(), offset.y(), offset.z(), offset.norm(), bias.mean_error_about_it_mm);
    out << line;
    std::snprintf(line, sizeof(line), "  rows more than %g mm off: %d\n", kFarOffMm, result.num_far_off);
    out << line;
    if (result.num_with_sigma[0] > 0) {
      out << "  within 2 sigma:";
      for (int axis = 0; axis < 5; ++axis) {
        if (result.num_with_sigma[axis] == 0) continue;
        std::snprintf(line, sizeof(line), " %s %.1f %%%s", kSigmaAxes[axis],
                      100.0 * result.num_within_two_sigma[axis] / result.num_with_sigma[axis], axis < 4 ? "," : "");
        out << line;
      }
      out << " (of " << result.num_with_sigma[0] << " rows with sigma)\n";
    }
    if (result.num_result_fish > 1 || result.num_gt_fish > 1) PrintTrackingFigures(result, out);
  }
}

void WriteEvaluationPlots(const std::vector<EvaluationResult>& results, const std::filesystem::path& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) FISHMOCAP_THROW(dir.string() << ": cannot create the plot folder (" << error.message() << ")");
  auto series = [&](std::vector<double> EvaluationResult::*member, const std::string& suffix) {
    std::vector<BoxPlotSeries> all;
    for (const EvaluationResult& result : results) all.push_back({result.label + suffix, result.*member});
    return all;
  };
  WriteBoxPlotSvg(dir / "position.svg", "Position error", "mm", series(&EvaluationResult::position_mm, ""));
  std::vector<BoxPlotSeries> rotation = series(&EvaluationResult::pitch_deg, " pitch");
  const std::vector<BoxPlotSeries> yaw = series(&EvaluationResult::yaw_deg, " yaw");
  rotation.insert(rotation.end(), yaw.begin(), yaw.end());
  WriteBoxPlotSvg(dir / "rotation.svg", "Pitch and yaw error", "degrees", rotation);
  WriteBoxPlotSvg(dir / "bending.svg", "Bending error (total lateral turning)", "degrees",
                  series(&EvaluationResult::bending_deg, ""));
  WriteBoxPlotSvg(dir / "joints.svg", "Mean joint error", "mm", series(&EvaluationResult::joint_mm, ""));
}

}  // namespace fishmocap
