// Shape estimation against ground truth: ray-traced masks of an individual
// that differs from the template (a deeper, narrower molly with larger fins),
// fitted with the template.
#include "fishmocap/fit/shape_estimation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "fishmocap/fit/ray_traced_contours.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/swim_motion.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

struct IndividualScene {
  Scene scene;
  FishModel template_model, individual;
  FishShape truth;
  std::vector<RefractiveCamera> cameras;
  std::unique_ptr<FishRig> rig;  // the individual's, on its full chain
  std::vector<FishPose> poses;   // of the individual, on its full chain
};

// paper-dataset-1 (two 1920×1080 views), the female molly at the preset's
// length as the template, and the individual: 20 % deeper, 15 % narrower,
// fins 20 % larger, at the same length; 6 swimming poses, 3 bend values.
const IndividualScene& TheScene() {
  static const IndividualScene* setup = [] {
    auto* s = new IndividualScene;
    const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1");
    s->scene = PresetScene(preset);
    s->template_model = PresetFishModel(preset);
    s->truth = FishShape::Identity(s->template_model);
    s->truth.height.assign(kShapeStations, 1.2);
    s->truth.width.assign(kShapeStations, 0.85);
    s->truth.fins.assign(s->truth.fins.size(), 1.2);
    s->individual = ApplyShape(s->template_model, s->truth);
    for (int c = 0; c < int(s->scene.cameras.size()); ++c) s->cameras.push_back(s->scene.MakeRefractiveCamera(c));
    RigOptions full_chain;  // the ground truth bends every joint
    full_chain.num_bend = int(FishRig(s->individual).chain().size()) - 1;
    s->rig = std::make_unique<FishRig>(s->individual, full_chain);
    const FishRig& rig = *s->rig;
    SwimOptions swim;
    swim.frame_rate = preset.frame_rate;
    swim.seed = 4;
    const std::vector<FishPose> motion =
        GenerateSwimming(rig, Eigen::Vector3d::Ones(), s->scene.tank, 1, 240, swim)[0].poses;
    for (int i = 0; i < 6; ++i) s->poses.push_back(motion[size_t(40 * i)]);
    return s;
  }();
  return *setup;
}

TEST(EstimateShape, RecoversAnIndividualFromTwoViews) {
  const IndividualScene& setup = TheScene();
  RigOptions rig_options;
  rig_options.num_bend = 3;
  const FishRig rig(setup.template_model, rig_options);
  // Each frame starts from the template's fit, as the tracker's pre-pass gives it.
  const ContourExtractor extractor(setup.template_model);
  FrameFitter template_fitter(rig, extractor, FitOptions());
  std::vector<ShapeFrame> frames;
  std::vector<double> template_errors;
  for (const FishPose& pose : setup.poses) {
    ShapeFrame frame;
    frame.views = MakeViews(setup.cameras, RayTracedContours(setup.scene, setup.individual, *setup.rig, pose));
    FishPose start = pose;
    start.root_position += Eigen::Vector3d(0.001, -0.001, 0.0005);
    start.yaw += Radians(2.0);
    start.bend.assign(size_t(rig.layout().num_bend), 0.0);
    const FitResult with_template = template_fitter.Fit(frame.views, rig.layout().Pack(start));
    frame.params = with_template.params;
    template_errors.push_back(1e3 * (Eigen::Vector3d(with_template.params.data()) - pose.root_position).norm());
    frames.push_back(frame);
  }
  const ShapeEstimate estimate = EstimateShape(setup.template_model, rig_options, FitOptions(), frames);
  std::printf("[ figures ] %d frames, %d iterations: rms %.3f -> %.3f px, scale %.4f\n", estimate.frames_used,
              estimate.iterations, estimate.rms_before_px, estimate.rms_after_px, estimate.scale);
  const std::vector<double> factors = estimate.shape.Factors(), truth = setup.truth.Factors();
  for (int k = 0; k < estimate.shape.NumFactors(); ++k) {
    std::printf("[ figures ]   %-18s %.3f (truth %.2f, sigma %.3f%s)\n", estimate.shape.FactorName(k).c_str(),
                factors[size_t(k)], truth[size_t(k)], estimate.sigmas[size_t(k)],
                estimate.observable[size_t(k)] ? "" : ", not observable");
  }
  EXPECT_LT(estimate.rms_after_px, 0.6 * estimate.rms_before_px);
  EXPECT_NEAR(estimate.scale, 1.0, 0.02);
  // The body's profile within 5 % at every station, the fins within 10 %.
  for (int s = 0; s < kShapeStations; ++s) {
    EXPECT_NEAR(estimate.shape.height[size_t(s)], 1.2, 0.05 * 1.2) << "height " << s;
    EXPECT_NEAR(estimate.shape.width[size_t(s)], 0.85, 0.05 * 0.85) << "width " << s;
  }
  for (size_t f = 0; f < estimate.shape.fins.size(); ++f) {
    EXPECT_NEAR(estimate.shape.fins[f], 1.2, 0.1 * 1.2) << estimate.shape.fin_groups[f];
  }
  // And the poses: the roots nearer the truth than the template's fits.
  double before = 0.0, after = 0.0;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!estimate.used[i]) continue;
    before += template_errors[i] / estimate.frames_used;
    after +=
        1e3 * (Eigen::Vector3d(estimate.params[i].data()) - setup.poses[i].root_position).norm() / estimate.frames_used;
  }
  std::printf(
      "[ figures ] mean root error over the %d frames used: %.3f mm with the template, %.3f mm with the "
      "estimated shape\n",
      estimate.frames_used, before, after);
  EXPECT_LT(after, 0.3);
  EXPECT_LT(after, before);
}

TEST(EstimateShape, InvalidArgumentsThrow) {
  const IndividualScene& setup = TheScene();
  EXPECT_THROW(EstimateShape(setup.template_model, RigOptions(), FitOptions(), {}), Error);
  ShapeEstimationOptions options;
  options.prior_sigma = 0.0;
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace fishmocap
