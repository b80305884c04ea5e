// A contour residual evaluation (the fit's residual loop) makes no heap
// allocation once its buffers have grown, also with named mesh groups and a
// separate (optional) group, and with two fish whose silhouettes overlap
// (the samples of one inside the other are hidden).
#include <gtest/gtest.h>

#include "fishmocap/fit/contour_residual.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/testing/allocation_counter.h"

namespace fishmocap {
namespace {

TEST(ContourResidual, NoAllocationOnceWarm) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1"));
  const FishModel model = MakeSpeciesModel("guppy");
  const FishRig rig(model, RigOptions{});  // one bend parameter
  const ContourExtractor extractor(model);
  std::vector<RefractiveCamera> cameras;
  for (int c = 0; c < int(scene.cameras.size()); ++c) cameras.push_back(scene.MakeRefractiveCamera(c));
  std::vector<double> params(rig.layout().Size(), 0.0);
  params[PoseLayout::kX] = scene.tank.inner_size.x() / 2;
  params[PoseLayout::kY] = scene.tank.inner_size.y() / 2;
  params[PoseLayout::kZ] = 0.4 * scene.tank.inner_size.z();
  params[PoseLayout::kYaw] = 0.5;
  params[PoseLayout::kBend] = 0.3;
  for (int i = 0; i < 3; ++i) params[rig.layout().ScaleIndex() + i] = 1.0;
  ContourOptions contour_options;
  contour_options.groups = {"body", "caudal_fin", "dorsal_fin"};  // names: copying the options would allocate
  contour_options.separate_groups = {"dorsal_fin"};
  // The observed points: the model's own contour, then the pose moved a little.
  std::vector<ViewObservation> views;
  for (const RefractiveCamera& camera : cameras) {
    ContourWorkspace workspace;
    ModelContour contour;
    extractor.ExtractPosed(rig, params, camera, contour_options, &workspace, &contour);
    ViewObservation view{&camera, {}};
    for (const ContourSample& sample : contour.samples) view.points.push_back(sample.pixel);
    ASSERT_GT(view.points.size(), 100u);
    views.push_back(std::move(view));
  }
  params[PoseLayout::kY] += 0.001;
  // With the symmetric term, and with a separate group (they do not combine).
  for (bool symmetric : {true, false}) {
    ComparatorOptions comparator;
    comparator.symmetric_weight = symmetric ? 0.5 : 0.0;
    ContourOptions options = contour_options;
    if (symmetric) options.separate_groups.clear();
    ContourResidual residual({FishModelRef{&rig, &extractor}}, comparator, options, Association::kPointToSegment);
    residual.SetViews(views);
    std::vector<double> residuals(residual.num_residuals()), jacobian(residuals.size() * residual.num_params(0));
    const double* parameter_blocks[] = {params.data()};
    double* jacobian_blocks[] = {jacobian.data()};
    for (bool with_jacobian : {false, true}) {
      const auto evaluate = [&] {
        ASSERT_TRUE(residual.Evaluate(parameter_blocks, residuals.data(), with_jacobian ? jacobian_blocks : nullptr));
      };
      // The first evaluation grows the buffers (which shows that the count works).
      EXPECT_GT(testing::CountAllocations(evaluate), 0) << "symmetric " << symmetric << ", jacobian " << with_jacobian;
      EXPECT_EQ(testing::CountAllocations(evaluate), 0) << "symmetric " << symmetric << ", jacobian " << with_jacobian;
    }
  }
  // Two fish, the second 8 mm behind the first and 3 mm up: they overlap in
  // every view, so both the silhouette tests and the hidden samples are used.
  std::vector<double> second = params;
  second[PoseLayout::kX] += 0.008;
  second[PoseLayout::kZ] += 0.003;
  ContourResidual residual({FishModelRef{&rig, &extractor}, FishModelRef{&rig, &extractor}}, ComparatorOptions{},
                           contour_options, Association::kPointToSegment);
  residual.SetViews(views);
  std::vector<double> residuals(residual.num_residuals());
  std::vector<double> jacobian0(residuals.size() * residual.num_params(0)), jacobian1(jacobian0.size());
  const double* parameter_blocks[] = {params.data(), second.data()};
  double* jacobian_blocks[] = {jacobian0.data(), jacobian1.data()};
  const auto evaluate = [&] {
    ASSERT_TRUE(residual.Evaluate(parameter_blocks, residuals.data(), jacobian_blocks));
    residual.ModelToObservedMedian();
  };
  EXPECT_GT(testing::CountAllocations(evaluate), 0) << "two fish";
  EXPECT_EQ(testing::CountAllocations(evaluate), 0) << "two fish";
}

}  // namespace
}  // namespace fishmocap
