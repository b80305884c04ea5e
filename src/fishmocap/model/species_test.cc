#include "fishmocap/model/species.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <functional>
#include <map>
#include <numeric>
#include <set>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Connected components of a triangle list (triangles sharing a vertex).
std::vector<std::vector<Eigen::Vector3i>> Components(const std::vector<Eigen::Vector3i>& triangles) {
  std::map<int, int> parent;
  std::function<int(int)> find = [&](int v) { return parent[v] == v ? v : parent[v] = find(parent[v]); };
  for (const Eigen::Vector3i& t : triangles) {
    for (int i = 0; i < 3; ++i) parent.emplace(t[i], t[i]);
  }
  for (const Eigen::Vector3i& t : triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  std::map<int, std::vector<Eigen::Vector3i>> components;
  for (const Eigen::Vector3i& t : triangles) components[find(t[0])].push_back(t);
  std::vector<std::vector<Eigen::Vector3i>> result;
  for (auto& [root, list] : components) result.push_back(list);
  return result;
}

TEST(Species, Nominal) {
  const std::vector<SpeciesInfo> species = BuiltInSpecies();
  ASSERT_GE(species.size(), 5u);
  for (const char* name :
       {"sailfin_molly_female", "sailfin_molly_male", "guppy", "three_spined_stickleback", "zebrafish"}) {
    EXPECT_TRUE(IsBuiltInSpecies(name)) << name;
  }
  for (const SpeciesInfo& info : species) {
    const FishModel model = MakeSpeciesModel(info.name);
    EXPECT_NO_THROW(model.Check());
    EXPECT_GE(model.vertices.size(), 800u) << info.name;
    EXPECT_LE(model.vertices.size(), 1500u) << info.name;
    for (const char* group : {"body", "caudal_fin", "dorsal_fin", "anal_fin", "pectoral_fins"}) {
      EXPECT_GE(model.FindGroup(group), 0) << info.name << " " << group;
    }
    EXPECT_EQ(model.joints[0].name, "head");
    for (const char* joint : {"spine_1", "spine_2", "spine_3", "spine_4", "caudal_1", "caudal_2", "caudal_3"}) {
      EXPECT_GE(model.FindJoint(joint), 0) << info.name << " " << joint;
    }
    // Total length from the table, within the fin-shape tolerance; snout towards +x.
    const auto bounds = model.Bounds();
    EXPECT_NEAR(bounds[1].x() - bounds[0].x(), info.length, 0.1 * info.length) << info.name;
    EXPECT_GT(bounds[1].x(), 0.0);
    EXPECT_LT(bounds[0].x(), -0.5 * info.length);
  }
  EXPECT_THROW(MakeSpeciesModel("goldfish"), Error);
}

// The zebrafish against its published proportions (species.cc): body depth
// 0.14 to 0.18 of the total length (a fifth of the standard length), slimmer
// than the female molly's, and a forked caudal fin: the fin's rear edge on
// the midline lies ahead of its lobes' tips.
// FishLength of every species: its vertices all lie on its triangles and its
// forward axis is its longest side, so the length is also the x extent of
// FishModel::Bounds and the longest side of the bounds (other measures of a
// length, which give the same numbers here). It is
// the table's length, or up to 7 % more where the caudal fin reaches past it
// (the mollies, the guppy).
TEST(Species, FishLengthIsTheForwardExtent) {
  for (const SpeciesInfo& info : BuiltInSpecies()) {
    const FishModel model = MakeSpeciesModel(info.name);
    const std::array<Eigen::Vector3d, 2> bounds = model.Bounds();
    const double length = FishLength(model);
    EXPECT_EQ(length, bounds[1].x() - bounds[0].x()) << info.name;
    EXPECT_EQ(length, (bounds[1] - bounds[0]).maxCoeff()) << info.name;
    EXPECT_GE(length, (1.0 - 1e-12) * info.length) << info.name;
    EXPECT_LT(length, 1.08 * info.length) << info.name;
  }
}

TEST(Species, ZebrafishIsSlenderWithAForkedCaudalFin) {
  auto extent = [](const FishModel& model, const char* group_name, int axis) {
    const MeshGroup& group = model.groups[size_t(model.FindGroup(group_name))];
    double low = 1e9, high = -1e9;
    for (const Eigen::Vector3i& t : group.triangles) {
      for (int i = 0; i < 3; ++i) {
        low = std::min(low, model.vertices[size_t(t[i])].position[axis]);
        high = std::max(high, model.vertices[size_t(t[i])].position[axis]);
      }
    }
    return high - low;
  };
  const FishModel zebrafish = MakeSpeciesModel("zebrafish");
  const FishModel molly = MakeSpeciesModel("sailfin_molly_female");
  const double length = zebrafish.Bounds()[1].x() - zebrafish.Bounds()[0].x();
  const double depth = extent(zebrafish, "body", 2) / length;
  std::printf("[ figures ] zebrafish: length %.1f mm, body depth %.3f of it (molly %.3f)\n", 1e3 * length, depth,
              extent(molly, "body", 2) / (molly.Bounds()[1].x() - molly.Bounds()[0].x()));
  EXPECT_NEAR(1e3 * length, 35.0, 2.0);
  EXPECT_GT(depth, 0.14);
  EXPECT_LT(depth, 0.18);
  EXPECT_LT(depth, extent(molly, "body", 2) / (molly.Bounds()[1].x() - molly.Bounds()[0].x()));
  // The caudal fin's rearmost point near the midline (|z| within a tenth of
  // its height of the fin's middle) against its rearmost point overall.
  const MeshGroup& caudal = zebrafish.groups[size_t(zebrafish.FindGroup("caudal_fin"))];
  double z_low = 1e9, z_high = -1e9;
  for (const Eigen::Vector3i& t : caudal.triangles) {
    for (int i = 0; i < 3; ++i) {
      z_low = std::min(z_low, zebrafish.vertices[size_t(t[i])].position.z());
      z_high = std::max(z_high, zebrafish.vertices[size_t(t[i])].position.z());
    }
  }
  const double middle = 0.5 * (z_low + z_high), band = 0.1 * (z_high - z_low);
  double rear_middle = 1e9, rear_tips = 1e9;
  for (const Eigen::Vector3i& t : caudal.triangles) {
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d& p = zebrafish.vertices[size_t(t[i])].position;
      rear_tips = std::min(rear_tips, p.x());
      if (std::abs(p.z() - middle) < band) rear_middle = std::min(rear_middle, p.x());
    }
  }
  std::printf("[ figures ] zebrafish caudal fork: midline %.2f mm ahead of the lobe tips\n",
              1e3 * (rear_middle - rear_tips));
  EXPECT_GT(rear_middle - rear_tips, 0.02 * length);
}

// Every group: every edge shared by exactly two triangles, once in each
// direction (closed, 2-manifold, consistently wound), no degenerate triangle,
// and every connected shell encloses a positive volume (outward normals).
TEST(Species, ClosedManifoldOutwardShells) {
  for (const SpeciesInfo& info : BuiltInSpecies()) {
    const FishModel model = MakeSpeciesModel(info.name);
    for (const MeshGroup& group : model.groups) {
      std::map<std::pair<int, int>, int> directed;
      for (const Eigen::Vector3i& t : group.triangles) {
        for (int i = 0; i < 3; ++i) ++directed[{t[i], t[(i + 1) % 3]}];
        const Eigen::Vector3d& a = model.vertices[t[0]].position;
        const Eigen::Vector3d& b = model.vertices[t[1]].position;
        const Eigen::Vector3d& c = model.vertices[t[2]].position;
        EXPECT_GT((b - a).cross(c - a).norm(), 1e-12) << info.name << " " << group.name;
      }
      int bad_edges = 0;
      for (const auto& [edge, count] : directed) {
        const auto reverse = directed.find({edge.second, edge.first});
        if (count != 1 || reverse == directed.end() || reverse->second != 1) ++bad_edges;
      }
      EXPECT_EQ(bad_edges, 0) << info.name << " " << group.name;
      const auto shells = Components(group.triangles);
      EXPECT_EQ(shells.size(), group.name == "pectoral_fins" ? 2u : 1u) << info.name << " " << group.name;
      for (const auto& shell : shells) {
        double six_volume = 0.0;
        for (const Eigen::Vector3i& t : shell) {
          six_volume +=
              model.vertices[t[0]].position.dot(model.vertices[t[1]].position.cross(model.vertices[t[2]].position));
        }
        EXPECT_GT(six_volume / 6.0, 0.0) << info.name << " " << group.name;
      }
    }
  }
}

TEST(Species, MaleMollyHasSail) {
  auto dorsal_height = [](const FishModel& model) {
    double top = -1.0;
    for (const Eigen::Vector3i& t : model.groups[model.FindGroup("dorsal_fin")].triangles) {
      for (int i = 0; i < 3; ++i) top = std::max(top, model.vertices[t[i]].position.z());
    }
    return top;
  };
  EXPECT_GT(dorsal_height(MakeSpeciesModel("sailfin_molly_male")),
            1.5 * dorsal_height(MakeSpeciesModel("sailfin_molly_female")));
}

// Weights blend neighbouring chain joints and vary smoothly along the length:
// the weighted joint position follows the vertex's position along x.
TEST(Species, SmoothSkinWeights) {
  for (const SpeciesInfo& info : BuiltInSpecies()) {
    const FishModel model = MakeSpeciesModel(info.name);
    const std::vector<Eigen::Matrix4d> rest = model.RestWorldFromJoint();
    std::vector<std::pair<double, double>> x_and_joint_x;
    for (const Vertex& vertex : model.vertices) {
      double sum = 0.0, joint_x = 0.0;
      std::set<int> used;
      for (int i = 0; i < 4; ++i) {
        EXPECT_GE(vertex.weights[i], 0.0);
        sum += vertex.weights[i];
        joint_x += vertex.weights[i] * rest[vertex.joints[i]](0, 3);
        if (vertex.weights[i] > 0.0) used.insert(vertex.joints[i]);
      }
      EXPECT_NEAR(sum, 1.0, 1e-12);
      ASSERT_LE(used.size(), 2u);
      if (used.size() == 2) {
        EXPECT_EQ(*used.rbegin() - *used.begin(), 1);  // neighbours in the chain
      }
      x_and_joint_x.emplace_back(vertex.position.x(), joint_x);
    }
    std::sort(x_and_joint_x.begin(), x_and_joint_x.end());
    for (size_t i = 1; i < x_and_joint_x.size(); ++i) {
      // Monotone in x, and no jump larger than the gap in x plus a joint spacing fraction.
      EXPECT_GE(x_and_joint_x[i].second, x_and_joint_x[i - 1].second - 1e-12);
      EXPECT_LE(x_and_joint_x[i].second - x_and_joint_x[i - 1].second,
                2.0 * (x_and_joint_x[i].first - x_and_joint_x[i - 1].first) + 2e-4)
          << info.name;
    }
  }
}

}  // namespace
}  // namespace fishmocap
