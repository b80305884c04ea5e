// `fishmocap evaluate`: compares result folders with ground truth.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace fishmocap {

// Errors of one result folder against the ground truth. The result's fish ids
// need not be the ground truth's (track numbers its fish 0..N-1 in its own
// order), so each result fish is first matched to a ground-truth fish: the
// cost of a pair is the mean |root_result − root_gt| over the frames where
// both have a posed row, and the one-to-one matching with the most pairs and,
// among those, the least total cost is chosen (exactly when either side has at
// most kMaxExactFishMatching fish, greedily by ascending cost beyond). A pair
// without common posed frames is not matched, except that fish left over on
// both sides with the same id keep it (so a single fish that is lost
// throughout is still counted lost, not missing). Rows are then compared by
// (frame, matched ground-truth fish). Definitions (docs/cli.md):
//   position: |root_result − root_gt|, mm;
//   position offset: root_result − root_gt (world frame), mm — its mean is the
//     systematic part of the position error (PositionBias);
//   yaw, pitch: absolute wrapped angle difference, degrees;
//   bending: |Σ bend_result − Σ bend_gt|, degrees — the total lateral turning
//     of the chain, comparable whatever the number of bend parameters;
//   joints: mean over the joints of both files of |p_result − p_gt|, mm;
//   tail: error of the last joint of the chain (the last joint per fish and
//     frame in the ground truth's joints.csv), mm.
struct EvaluationResult {
  std::string label;  // the folder's name
  std::vector<double> position_mm, yaw_deg, pitch_deg, bending_deg, joint_mm, tail_mm;
  std::vector<Eigen::Vector3d> position_offset_mm;  // one per position_mm entry
  int num_gt = 0;       // (frame, fish) rows in the ground truth
  int num_missing = 0;  // of those, without a result row
  int num_lost = 0;     // result rows without a pose (lost, no_silhouette, no_input)
  int num_uncertain = 0;  // result rows marked uncertain (fitted, position left open: not compared)
  int num_ambiguous = 0;  // result rows marked ambiguous (fitted, a mirror pose as good: not compared)
  // Result rows marked depth_uncertain (trusted but along a line of sight):
  // their σ is checked (num_within_two_sigma), their errors are not compared.
  int num_depth_uncertain = 0;
  int num_result_fish = 0, num_gt_fish = 0;     // distinct fish ids in each params.csv
  std::vector<std::pair<int, int>> fish_matches;  // (result id, gt id), by increasing result id
  int num_unmatched_rows = 0;  // posed rows of result fish without a match: not compared
  // The calibration of the result's uncertainties (params.csv's sigma_*
  // columns), per axis x, y, z, yaw, pitch (kSigmaAxes): of the compared and
  // the depth_uncertain rows with a known σ > 0 on that axis (0: held fixed), how many, and how many have |error| <= 2σ
  // (the signed error on each axis; yaw and pitch wrapped).
  std::array<int, 5> num_with_sigma{}, num_within_two_sigma{};
  int num_far_off = 0;  // compared rows more than kFarOffMm from the truth

  // The multi-object tracking figures: from a second matching, made frame by
  // frame and independent of fish_matches (CLEAR-MOT, Bernardin &
  // Stiefelhagen 2008). A ground-truth fish's gate is half its length (the
  // model's length along body x times the fish's scale_x when a model.glb
  // lies in or above the ground-truth folder, else the length of its joint
  // chain in its first ground-truth frame). The candidates of a frame are the
  // result's rows with a position: a trusted pose (StatusHasPose) or
  // "uncertain". The distance of a gt row from a candidate is that of the
  // roots, or, for an uncertain or depth_uncertain candidate when there is a scene, of the gt
  // root from the candidate's viewing ray in the scene's first camera (its
  // root's pixel back-projected): an uncertain row's position is open along
  // that ray (with one camera, its depth), so only its pixel counts. Per
  // frame, each correspondence of the previous frame is kept while both rows
  // exist and their distance stays within the gt fish's gate; the remaining gt
  // fish and candidates are assigned one to one within the gates, with the
  // most pairs and the least total distance (OptimalAssignment). Definitions
  // (docs/cli.md):
  std::map<int, double> fish_length_mm;  // by gt fish id, the length its gate is half of
  bool fish_length_from_model = false;   // else from the joint chains
  // A gt fish matched to another result id than at its last match.
  int num_id_switches = 0;
  // Gt rows matched to a candidate, and of those to a trusted pose
  // (StatusHasPose).
  int num_matched = 0, num_fitted = 0;
  // Candidates left without a match while within the gate of a gt fish that
  // another candidate matched, and the frames with one while some gt fish of
  // the frame has no match.
  int num_duplicate_rows = 0, num_duplicate_frames_with_a_miss = 0;
  // Of every matched pair, uncertain rows included (with one camera, as for a
  // shoal seen from the top, every row may be uncertain; its pixels are what
  // the view fixes): the error of the head point in mm and in pixels of the
  // scene's first camera (exact refraction; the pairs whose two points both
  // project into its image), and the pitch error, degrees. For uncertain and
  // depth_uncertain rows (with a scene) the mm error is across the line of
  // sight: the gt head's distance from the row's viewing ray. The head point is
  // the root joint, params.csv's x,y,z: for the built-in species the joint
  // "head", the first of the chain, about a quarter of the length behind the
  // snout, as no joint sits at the snout (joints.csv has no rows of
  // uncertain poses).
  std::vector<double> head_mm, head_px, frame_pitch_deg;
  // Whether a scene.json lies in or above the ground-truth folder; without
  // one, head_px and num_rows_out_of_water are not computed.
  bool has_scene = false;
  // Result rows with a trusted pose of which some joint lies outside the
  // water volume [0,W]×[0,D]×[0,water_level] (boundary inside).
  int num_rows_out_of_water = 0;
};

// The axes of EvaluationResult::num_with_sigma, and the distance beyond which
// a compared row counts as far off (DESIGN.md: "trusted fits far off").
inline constexpr const char* kSigmaAxes[5] = {"x", "y", "z", "yaw", "pitch"};
inline constexpr double kFarOffMm = 5.0;

// Up to this many fish on the smaller side, the fish matching of Evaluate is
// exact; beyond, greedy.
constexpr int kMaxExactFishMatching = 8;

// The mean position offset (the bias, mm; zero without values) and the mean
// of |offset − bias| over the rows (the error that remains once the bias is
// removed, mm).
struct PositionBias {
  Eigen::Vector3d mean_offset_mm = Eigen::Vector3d::Zero();
  double mean_error_about_it_mm = 0.0;
};
PositionBias ComputePositionBias(const EvaluationResult& result);

// Reads gt_dir/params.csv (or gt_dir/gt/params.csv) and joints.csv, and the
// same of result_dir, and the scene.json and model.glb of gt_dir or its
// parent when present (FindResultScene, FindResultModel). Throws
// fishmocap::Error naming a missing or malformed file.
EvaluationResult Evaluate(const std::filesystem::path& gt_dir, const std::filesystem::path& result_dir);

// Prints a table: per result, the counts, the fish matching (when either side
// has more than one fish or an id changes) and the unmatched rows (when there
// are any), then mean / median / std / max of each error and the position bias,
// and, when either side has more than one fish, the tracking figures of the
// per-frame matching.
void PrintEvaluation(const std::vector<EvaluationResult>& results, std::ostream& out);

// Writes box plots (SVG) of each error, results side by side:
// position.svg, rotation.svg (yaw and pitch), bending.svg, joints.svg.
void WriteEvaluationPlots(const std::vector<EvaluationResult>& results, const std::filesystem::path& dir);

}  // namespace fishmocap
