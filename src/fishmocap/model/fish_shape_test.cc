// The shape deformation against measurements of the deformed mesh: the
// body's extents at the stations, the fins' extents, and fins that stay on
// the body.
#include "fishmocap/model/fish_shape.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "fishmocap/model/species.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The z extent of a group's vertices.
std::pair<double, double> HeightRange(const FishModel& model, const std::string& group) {
  double low = 1e9, high = -1e9;
  for (const Eigen::Vector3i& t : model.groups[size_t(model.FindGroup(group))].triangles) {
    for (int i = 0; i < 3; ++i) {
      low = std::min(low, model.vertices[size_t(t[i])].position.z());
      high = std::max(high, model.vertices[size_t(t[i])].position.z());
    }
  }
  return {low, high};
}

TEST(FishShape, IdentityLeavesTheModel) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  const FishShape identity = FishShape::Identity(model);
  EXPECT_EQ(model.groups[size_t(BodyGroup(model))].name, "body");
  EXPECT_EQ(identity.fin_groups, (std::vector<std::string>{"caudal_fin", "dorsal_fin", "anal_fin", "pectoral_fins"}));
  const FishModel same = ApplyShape(model, identity);
  for (size_t v = 0; v < model.vertices.size(); ++v) {
    EXPECT_LT((same.vertices[v].position - model.vertices[v].position).norm(), 1e-12) << v;
  }
}

// A height profile that falls from head to tail and a uniformly narrower
// body: the deformed body's extents at the stations over the template's.
TEST(FishShape, ProfilesScaleTheBodyAtTheStations) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  FishShape shape = FishShape::Identity(model);
  shape.height = {1.3, 1.15, 1.0, 0.9, 0.8};
  shape.width.assign(kShapeStations, 0.8);
  const FishModel shaped = ApplyShape(model, shape);
  EXPECT_NO_THROW(shaped.Check());
  const BodyProfile before = MeasureBodyProfile(model), after = MeasureBodyProfile(shaped);
  for (int s = 0; s < kShapeStations; ++s) {
    const double height = after.height[size_t(s)] / before.height[size_t(s)];
    const double width = after.width[size_t(s)] / before.width[size_t(s)];
    std::printf("[ figures ] station %.1f: height x%.3f (asked %.2f), width x%.3f (asked 0.8)\n",
                kShapeStationFractions[s], height, shape.height[size_t(s)], width);
    EXPECT_NEAR(height, shape.height[size_t(s)], 0.03) << s;
    EXPECT_NEAR(width, 0.8, 0.01) << s;
  }
}

// Fins 20 % larger on a 30 % deeper body: each fin's extent is 1.2 times
// the template's, and the dorsal fin still rises from the body's back.
TEST(FishShape, FinsScaleAboutTheirBaseAndStayOnTheBody) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  FishShape shape = FishShape::Identity(model);
  shape.height.assign(kShapeStations, 1.3);
  shape.fins.assign(shape.fins.size(), 1.2);
  const FishModel shaped = ApplyShape(model, shape);
  for (const std::string& fin : shape.fin_groups) {
    EXPECT_NEAR(FinExtent(shaped, fin) / FinExtent(model, fin), 1.2, 1e-9) << fin;
  }
  // The dorsal fin's lowest point lies inside the body's height range, and
  // its top above the template's by the body's and the fin's growth.
  const auto body = HeightRange(shaped, "body");
  const auto dorsal = HeightRange(shaped, "dorsal_fin"), template_dorsal = HeightRange(model, "dorsal_fin");
  EXPECT_LT(dorsal.first, body.second);
  EXPECT_GT(dorsal.first, body.first);
  EXPECT_GT(dorsal.second, template_dorsal.second);
  // The caudal fin's length along x grows by its factor.
  auto x_extent = [](const FishModel& m, const std::string& group) {
    double low = 1e9, high = -1e9;
    for (const Eigen::Vector3i& t : m.groups[size_t(m.FindGroup(group))].triangles) {
      for (int i = 0; i < 3; ++i) {
        low = std::min(low, m.vertices[size_t(t[i])].position.x());
        high = std::max(high, m.vertices[size_t(t[i])].position.x());
      }
    }
    return high - low;
  };
  EXPECT_NEAR(x_extent(shaped, "caudal_fin") / x_extent(model, "caudal_fin"), 1.2, 1e-9);
}

TEST(FishShape, InvalidShapesThrow) {
  const FishModel model = MakeSpeciesModel("guppy");
  FishShape shape = FishShape::Identity(model);
  shape.height[2] = 0.0;
  EXPECT_THROW(ApplyShape(model, shape), Error);
  shape = FishShape::Identity(model);
  shape.fin_groups.pop_back();
  shape.fins.pop_back();
  EXPECT_THROW(ApplyShape(model, shape), Error);
  shape = FishShape::Identity(model);
  std::vector<double> factors = shape.Factors();
  factors.push_back(1.0);
  EXPECT_THROW(shape.SetFactors(factors), Error);
}

}  // namespace
}  // namespace fishmocap
