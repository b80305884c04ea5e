#include "fishmocap/synth/swim_motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Extents of the scaled rest model around its root (metres, body frame).
struct BodyExtent {
  double front = 0.0, back = 0.0;  // along +x and −x
  double half_width = 0.0;         // max |y|
  double up = 0.0, down = 0.0;     // along +z and −z
};

BodyExtent MeasureBody(const FishRig& rig, const Eigen::Vector3d& scale) {
  BodyExtent extent;
  for (const Eigen::Vector3d& rest : rig.rest_positions()) {
    const Eigen::Vector3d p = rest.cwiseProduct(scale);
    extent.front = std::max(extent.front, p.x());
    extent.back = std::max(extent.back, -p.x());
    extent.half_width = std::max(extent.half_width, std::abs(p.y()));
    extent.up = std::max(extent.up, p.z());
    extent.down = std::max(extent.down, -p.z());
  }
  return extent;
}

// A centripetal-free uniform Catmull-Rom spline through waypoints, sampled
// densely and re-parametrised by arc length.
class ArcLengthPath {
 public:
  explicit ArcLengthPath(const std::vector<Eigen::Vector3d>& waypoints) {
    constexpr int kSamplesPerSpan = 64;
    const int n = static_cast<int>(waypoints.size());
    auto at = [&](int i) { return waypoints[std::clamp(i, 0, n - 1)]; };
    for (int span = 0; span + 1 < n; ++span) {
      const Eigen::Vector3d p0 = at(span - 1), p1 = at(span), p2 = at(span + 1), p3 = at(span + 2);
      for (int k = 0; k < kSamplesPerSpan; ++k) {
        const double t = static_cast<double>(k) / kSamplesPerSpan;
        const double t2 = t * t, t3 = t2 * t;
        points_.push_back(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                                 (-p0 + 3 * p1 - 3 * p2 + p3) * t3));
      }
    }
    points_.push_back(waypoints.back());
    lengths_.push_back(0.0);
    for (size_t i = 1; i < points_.size(); ++i) lengths_.push_back(lengths_.back() + (points_[i] - points_[i - 1]).norm());
  }
  double length() const { return lengths_.back(); }
  // Position at arc length s (clamped).
  Eigen::Vector3d At(double s) const {
    s = std::clamp(s, 0.0, length());
    const size_t i = std::min<size_t>(std::upper_bound(lengths_.begin(), lengths_.end(), s) - lengths_.begin(),
                                      lengths_.size() - 1);
    if (i == 0) return points_.front();
    const double span = lengths_[i] - lengths_[i - 1];
    const double f = span > 0 ? (s - lengths_[i - 1]) / span : 0.0;
    return (1 - f) * points_[i - 1] + f * points_[i];
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<double> lengths_;
};

double Smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// A face of the water volume: distance of a point inside (metres).
double DistanceToFace(const Tank& tank, int face, const Eigen::Vector3d& p) {
  switch (face) {
    case 0: return p.y();                              // front window
    case 1: return tank.inner_size.y() - p.y();        // back window
    case 2: return p.x();                              // left wall
    case 3: return tank.inner_size.x() - p.x();        // right wall
    case 4: return p.z();                              // bottom
    default: return tank.water_level - p.z();          // water surface
  }
}
Eigen::Vector3d FaceInwardNormal(int face) {
  static const Eigen::Vector3d normals[6] = {Eigen::Vector3d::UnitY(),  -Eigen::Vector3d::UnitY(),
                                             Eigen::Vector3d::UnitX(),  -Eigen::Vector3d::UnitX(),
                                             Eigen::Vector3d::UnitZ(),  -Eigen::Vector3d::UnitZ()};
  return normals[face];
}
constexpr int kFrontFace = 0;
constexpr int kRightFace = 3;

// Root waypoints of one lap pattern: interior points, then a pass along the
// front window, interior, a pass along the right window, and so on.
std::vector<Eigen::Vector3d> MakeWaypoints(const Tank& tank, const BodyExtent& body, const SwimOptions& options,
                                           double total_length, std::mt19937_64& random) {
  const double reach = body.back + options.wall_margin;  // room to turn anywhere
  const Eigen::Vector3d low(reach, reach, body.down + body.back * std::sin(options.max_pitch) + options.wall_margin);
  const Eigen::Vector3d high(tank.inner_size.x() - reach, tank.inner_size.y() - reach,
                             tank.water_level - body.up - body.back * std::sin(options.max_pitch) - options.wall_margin);
  FISHMOCAP_CHECK((high - low).minCoeff() > 0)
      << "the fish (length " << body.front + body.back << " m) does not fit in the water with the margins";
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(random); };
  auto interior = [&](const Eigen::Vector3d& previous) {
    Eigen::Vector3d point;
    for (int attempt = 0; attempt < 50; ++attempt) {
      for (int k = 0; k < 3; ++k) point(k) = uniform(low(k), high(k));
      const Eigen::Vector3d step = point - previous;
      // Keep the climb within the pitch limit and the steps long enough.
      if (step.head<2>().norm() > 0.3 * (high - low).head<2>().norm() &&
          std::abs(step.z()) < 0.5 * std::tan(options.max_pitch) * step.head<2>().norm()) {
        break;
      }
    }
    return point;
  };
  // A close pass: the root runs parallel to the face at a distance that puts the
  // body near the target gap (refined after posing).
  const double pass_gap = body.half_width + 0.5 * (options.close_pass_min + options.close_pass_max);
  const double pass_length = std::min(0.5 * (high.x() - low.x()), 3.0 * (body.front + body.back));
  std::vector<Eigen::Vector3d> waypoints = {interior(0.5 * (low + high))};
  double length = 0.0;
  for (int step = 0; length < total_length * 1.2 + 0.1; ++step) {
    const Eigen::Vector3d& previous = waypoints.back();
    std::vector<Eigen::Vector3d> next;
    const double z = uniform(low.z(), high.z());
    if (step % 4 == 1) {  // along the front window
      const double x0 = uniform(low.x(), high.x() - pass_length);
      const bool rightwards = uniform(0, 1) < 0.5;
      next = {{rightwards ? x0 : x0 + pass_length, pass_gap, z}, {rightwards ? x0 + pass_length : x0, pass_gap, z}};
    } else if (step % 4 == 3) {  // along the right window
      const double side_length = std::min(pass_length, high.y() - low.y());
      const double y0 = uniform(low.y(), high.y() - side_length);
      const double x = tank.inner_size.x() - pass_gap;
      next = {{x, y0, z}, {x, y0 + side_length, z}};
    } else {
      next = {interior(previous)};
    }
    for (const Eigen::Vector3d& point : next) {
      length += (point - waypoints.back()).norm();
      waypoints.push_back(point);
    }
  }
  return waypoints;
}

// Burst-and-glide schedule: per frame an activity in [0, 1] (0 glide, 1 burst).
std::vector<double> MakeActivity(int num_frames, const SwimOptions& options, std::mt19937_64& random) {
  std::vector<double> activity(num_frames, 0.0);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(random); };
  double time = 0.0;
  const double duration = num_frames / options.frame_rate;
  std::vector<std::pair<double, double>> bursts;  // [start, end) seconds
  while (time < duration) {
    const double glide = uniform(0.4, 1.2) * (1.0 - options.burst_fraction) / 0.7;
    const double burst = uniform(0.3, 0.7) * options.burst_fraction / 0.3;
    bursts.emplace_back(time + glide, time + glide + burst);
    time += glide + burst;
  }
  constexpr double kRamp = 0.12;  // seconds
  for (int frame = 0; frame < num_frames; ++frame) {
    const double t = frame / options.frame_rate;
    for (const auto& [start, end] : bursts) {
      activity[frame] = std::max(activity[frame], Smoothstep((t - start) / kRamp) * Smoothstep((end - t) / kRamp));
    }
  }
  return activity;
}

// The joint chain at rest, per chain joint: the arc-length fraction from the
// root (0 … 1) and the scaled length of the segment that ends at the joint
// (metres; 0 for the root).
struct ChainGeometry {
  std::vector<double> arc, segment;
};

ChainGeometry MeasureChain(const FishRig& rig, const Eigen::Vector3d& scale) {
  const int num_bend = static_cast<int>(rig.chain().size()) - 1;
  std::vector<Eigen::Vector3d> rest_joints = rig.JointPositions(FishPose{
      Eigen::Vector3d::Zero(), 0, 0, 0, std::vector<double>(num_bend, 0.0), {}, scale});
  ChainGeometry chain;
  chain.arc.assign(rig.chain().size(), 0.0);
  chain.segment.assign(rig.chain().size(), 0.0);
  for (size_t c = 1; c < rig.chain().size(); ++c) {
    chain.segment[c] = (rest_joints[rig.chain()[c]] - rest_joints[rig.chain()[c - 1]]).norm();
    chain.arc[c] = chain.arc[c - 1] + chain.segment[c];
  }
  for (double& value : chain.arc) value /= chain.arc.back();
  return chain;
}

// Interaction::kMeeting: where fish `fish` is at time t (seconds) relative
// to the start of the path, metres of arc length, and how far its heading
// has turned from the path's tangent (radians). The pair fish / 2 is
// centred on a point that moves on at a third of the cruise speed; the fish
// 2p behind it, 2p + 1 ahead. Each cycle: they swim at each other
// (kSwim seconds) until the roots are 1.6 times the root-to-snout extent
// apart (the snouts overlap), both turn round there quickly (kTurnMeeting, a
// startle), swim apart until a body length farther, and turn round slowly
// (kTurnApart).
struct MeetingPlace {
  double arc = 0.0, facing = 0.0;
};
MeetingPlace MeetingAt(int fish, double t, const BodyExtent& body, const SwimOptions& options) {
  constexpr double kSwim = 1.0, kTurnMeeting = 0.1, kTurnApart = 0.4;         // seconds
  const double near = 0.8 * body.front, far = near + body.front + body.back;  // half the roots' distance, metres
  const double phase = std::fmod(t, 2 * kSwim + kTurnMeeting + kTurnApart);
  double half = far, turns = 0.0;  // half turns made this cycle
  if (phase < kSwim) {
    half = far + (near - far) * Smoothstep(phase / kSwim);
  } else if (phase < kSwim + kTurnMeeting) {
    half = near;
    turns = Smoothstep((phase - kSwim) / kTurnMeeting);
  } else if (phase < 2 * kSwim + kTurnMeeting) {
    half = near + (far - near) * Smoothstep((phase - kSwim - kTurnMeeting) / kSwim);
    turns = 1.0;
  } else {
    turns = 1.0 + Smoothstep((phase - 2 * kSwim - kTurnMeeting) / kTurnApart);
  }
  const double centre = options.cruise_speed * t / 3.0 + (fish / 2) * 3.0 * far;
  const bool ahead = fish % 2 == 1;
  return {ahead ? centre + half : centre - half, (ahead ? kPi : 0.0) + kPi * turns};
}

// The poses of fish `fish` along `path`: speed and tail beat follow its
// activity; followers trail the leader, schooling fish swim beside it,
// meeting fish swim back and forth (MeetingAt); the body bends with a
// travelling wave plus the path's curvature. Draws from
// `random` in a fixed order: the activity, the orbit rate and phase, the
// beat phase.
FishMotion SwimAlongPath(const ArcLengthPath& path, int fish, int num_frames, const BodyExtent& body,
                         const ChainGeometry& chain, const Eigen::Vector3d& scale, const SwimOptions& options,
                         std::mt19937_64& random) {
  const int num_bend = static_cast<int>(chain.arc.size()) - 1;
  const double body_length = body.front + body.back;
  const std::vector<double>& arc = chain.arc;
  const std::vector<double> activity = MakeActivity(num_frames, options, random);
  // Followers trail by a delay and circle the leader's path at a radius that
  // keeps the bodies apart; schooling fish swim beside it.
  const double delay = options.interaction == Interaction::kFollowing ? fish * 0.6 : 0.0;  // seconds
  const bool meeting = options.interaction == Interaction::kMeeting;
  const double radius = fish == 0 || options.interaction == Interaction::kIndependent || meeting
                            ? 0.0
                            : 1.3 * std::max(body.up + body.down, 2 * body.half_width);
  const double orbit_rate = 2 * kPi / std::uniform_real_distribution<double>(4.0, 8.0)(random);  // rad/s
  const double orbit_phase = std::uniform_real_distribution<double>(0, 2 * kPi)(random);
  // Speed follows the activity; the arc length is its integral.
  double arc_position = 0.0;
  double beat_phase = std::uniform_real_distribution<double>(0, 2 * kPi)(random);
  FishMotion motion;
  motion.poses.resize(num_frames);
  motion.tail_beat_hz.resize(num_frames);
  const double lead = options.cruise_speed * 3.0;  // start a little way along the path
  for (int frame = 0; frame < num_frames; ++frame) {
    const double a = activity[frame];
    const double speed = options.cruise_speed * (0.55 + 0.9 * a);
    const double hz = options.tail_beat_min_hz + a * (options.tail_beat_max_hz - options.tail_beat_min_hz);
    motion.tail_beat_hz[frame] = hz;
    FishPose& pose = motion.poses[frame];
    const MeetingPlace place = meeting ? MeetingAt(fish, frame / options.frame_rate, body, options) : MeetingPlace{};
    const double s = lead + (meeting ? place.arc : arc_position - options.cruise_speed * delay);
    const double along = std::cos(place.facing);  // 1 heading along the path, −1 back along it
    const Eigen::Vector3d ahead = path.At(s + 0.004), behind = path.At(s - 0.004);
    const Eigen::Vector3d tangent = (ahead - behind).normalized();
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (radius > 0) {
      const Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(tangent).normalized();
      const Eigen::Vector3d up = tangent.cross(side).normalized();
      const double angle = options.interaction == Interaction::kSchooling
                               ? (fish % 2 ? 0.0 : kPi) + 0.3 * std::sin(orbit_rate * frame / options.frame_rate)
                               : orbit_phase + orbit_rate * frame / options.frame_rate;
      offset = radius * (std::ceil(fish / 2.0)) * (std::cos(angle) * side + std::sin(angle) * up);
    }
    const Eigen::Vector3d on_path = path.At(s);
    pose.root_position = on_path + offset;
    pose.yaw = std::atan2(tangent.y(), tangent.x());
    if (meeting) pose.yaw = std::remainder(pose.yaw + place.facing, 2 * kPi);
    pose.pitch =
        std::clamp(along * std::asin(std::clamp(tangent.z(), -1.0, 1.0)), -options.max_pitch, options.max_pitch);
    // Turning bend: the body follows the horizontal curvature of the path.
    const Eigen::Vector3d to_ahead = path.At(s + 0.25 * body_length) - on_path;
    const Eigen::Vector3d from_behind = on_path - path.At(s - 0.25 * body_length);
    const double heading_change = std::remainder(
        std::atan2(to_ahead.y(), to_ahead.x()) - std::atan2(from_behind.y(), from_behind.x()), 2 * kPi);
    const double curvature = along * heading_change / (0.5 * body_length);  // 1/m, positive turning left
    pose.scale = scale * (options.fish_sizes.empty() ? 1.0 : options.fish_sizes[size_t(fish)]);
    pose.bend.assign(num_bend, 0.0);
    const double amplitude = options.tail_amplitude * (0.3 + 0.7 * a);
    for (int c = 1; c <= num_bend; ++c) {
      // Travelling wave, one body length long, growing towards the tail.
      const double envelope = 0.15 + 0.85 * arc[c] * arc[c];
      pose.bend[c - 1] = amplitude * envelope * std::sin(beat_phase - 2 * kPi * arc[c]) / std::sqrt(num_bend / 4.0) +
                         curvature * chain.segment[c];
    }
    arc_position += speed / options.frame_rate;
    beat_phase += 2 * kPi * hz / options.frame_rate;
  }
  return motion;
}

// Keeps the body inside the water with the wall margin, and at the target
// gap during the close passes: six rounds of a smoothed correction of the
// root along the faces' normals.
void KeepInsideWater(const FishRig& rig, const Tank& tank, const BodyExtent& body, const SwimOptions& options,
                     FishMotion* motion) {
  const int num_frames = static_cast<int>(motion->poses.size());
  std::vector<Eigen::Vector3d> vertices;
  const double target_gap = 0.5 * (options.close_pass_min + options.close_pass_max);
  for (int round = 0; round < 6; ++round) {
    std::vector<Eigen::Vector3d> correction(num_frames, Eigen::Vector3d::Zero());
    for (int frame = 0; frame < num_frames; ++frame) {
      rig.PoseVertices(motion->poses[frame], &vertices);
      for (int face = 0; face < 6; ++face) {
        double nearest = std::numeric_limits<double>::infinity();
        for (const Eigen::Vector3d& vertex : vertices) nearest = std::min(nearest, DistanceToFace(tank, face, vertex));
        // A close pass: the root runs along the front or right window.
        const bool passing = (face == kFrontFace || face == kRightFace) &&
                             DistanceToFace(tank, face, motion->poses[frame].root_position) <
                                 body.half_width + 2 * options.close_pass_max;
        const double wanted = passing ? target_gap : options.wall_margin;
        if (passing || nearest < wanted) correction[frame] += (wanted - nearest) * FaceInwardNormal(face);
      }
    }
    // Spread each push over neighbouring frames (a running maximum of its
    // size), then smooth, so the corrected path stays smooth.
    const int half = static_cast<int>(0.15 * options.frame_rate);
    std::vector<Eigen::Vector3d> spread(num_frames, Eigen::Vector3d::Zero());
    for (int frame = 0; frame < num_frames; ++frame) {
      for (int k = -half; k <= half; ++k) {
        const Eigen::Vector3d& other = correction[std::clamp(frame + k, 0, num_frames - 1)];
        for (int axis = 0; axis < 3; ++axis) {
          if (std::abs(other(axis)) > std::abs(spread[frame](axis))) spread[frame](axis) = other(axis);
        }
      }
    }
    for (int frame = 0; frame < num_frames; ++frame) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double weights = 0.0;
      for (int k = -half; k <= half; ++k) {
        const double w = std::exp(-0.5 * std::pow(k / (0.5 * half + 1.0), 2));
        sum += w * spread[std::clamp(frame + k, 0, num_frames - 1)];
        weights += w;
      }
      motion->poses[frame].root_position += sum / weights;
    }
  }
}

}  // namespace

void SwimOptions::Check() const {
  FISHMOCAP_CHECK(frame_rate > 0 && cruise_speed > 0) << "frame rate and speed must be positive";
  FISHMOCAP_CHECK(tail_beat_min_hz > 0 && tail_beat_max_hz >= tail_beat_min_hz) << "tail-beat range";
  FISHMOCAP_CHECK(burst_fraction >= 0 && burst_fraction <= 1) << "burst_fraction must be in [0, 1]";
  for (double size : fish_sizes) FISHMOCAP_CHECK(size > 0 && std::isfinite(size)) << "fish sizes must be > 0";
  FISHMOCAP_CHECK(close_pass_min > 0 && close_pass_max >= close_pass_min) << "close-pass range";
  FISHMOCAP_CHECK(wall_margin > 0 && max_pitch > 0 && max_pitch < kPi / 2) << "margins and pitch";
}

std::vector<FishMotion> GenerateSwimming(const FishRig& rig, const Eigen::Vector3d& scale, const Tank& tank,
                                         int num_fish, int num_frames, const SwimOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(num_fish >= 1 && num_frames >= 1);
  FISHMOCAP_CHECK(options.fish_sizes.empty() || int(options.fish_sizes.size()) == num_fish)
      << "one size per fish, or none";
  const int num_bend = static_cast<int>(rig.chain().size()) - 1;
  FISHMOCAP_CHECK_EQ(rig.layout().num_bend, num_bend) << "ground truth bends every chain joint";
  std::mt19937_64 random(options.seed);
  const BodyExtent body = MeasureBody(rig, scale);
  const ChainGeometry chain = MeasureChain(rig, scale);

  const double duration = num_frames / options.frame_rate;
  std::vector<ArcLengthPath> paths;
  const int num_paths = options.interaction == Interaction::kIndependent ? num_fish : 1;
  for (int p = 0; p < num_paths; ++p) {
    paths.emplace_back(MakeWaypoints(tank, body, options, options.cruise_speed * 1.6 * (duration + 5.0), random));
  }
  std::vector<FishMotion> motions;
  for (int fish = 0; fish < num_fish; ++fish) {
    const ArcLengthPath& path = paths[options.interaction == Interaction::kIndependent ? fish : 0];
    motions.push_back(SwimAlongPath(path, fish, num_frames, body, chain, scale, options, random));
  }
  for (FishMotion& motion : motions) KeepInsideWater(rig, tank, body, options, &motion);
  return motions;
}

}  // namespace fishmocap
