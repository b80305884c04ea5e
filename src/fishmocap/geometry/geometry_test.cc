#include <gtest/gtest.h>

#include "fishmocap/geometry/ray.h"
#include "fishmocap/geometry/rigid3.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {
namespace {

using testing::Uniform;

Rigid3d RandomRigid() {
  return Rigid3d(Eigen::Quaterniond(Eigen::Vector4d(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1))),
                 Eigen::Vector3d(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1)));
}

TEST(Rigid3d, Nominal) {
  // A quarter turn about z then a shift: (1,0,0) -> (0,1,0) + (1,2,3).
  const Rigid3d b_from_a(Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ())),
                         Eigen::Vector3d(1, 2, 3));
  EXPECT_LT((b_from_a * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(1, 3, 3)).norm(), 1e-15);
}

TEST(Rigid3d, InverseAndCompositionAgreeWithMatrices) {
  for (int trial = 0; trial < 100; ++trial) {
    const Rigid3d b_from_a = RandomRigid();
    const Rigid3d c_from_b = RandomRigid();
    const Eigen::Matrix4d expected = c_from_b.ToMatrix() * b_from_a.ToMatrix();
    EXPECT_LT(((c_from_b * b_from_a).ToMatrix() - expected).norm(), 1e-12);
    EXPECT_LT((b_from_a.Inverse().ToMatrix() - b_from_a.ToMatrix().inverse()).norm(), 1e-12);
  }
}

TEST(IntersectRaysLeastSquares, MeetingRaysGiveTheirCommonPoint) {
  const Eigen::Vector3d target(0.1, -0.2, 0.3);
  Ray3d rays[3];
  for (Ray3d& ray : rays) {
    ray.origin = Eigen::Vector3d(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1));
    ray.direction = (target - ray.origin).normalized();
  }
  Eigen::Vector3d point;
  ASSERT_TRUE(IntersectRaysLeastSquares(rays, 3, &point));
  EXPECT_LT((point - target).norm(), 1e-12);
}

TEST(IntersectRaysLeastSquares, ParallelRaysFail) {
  const Ray3d rays[2] = {{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitZ()},
                         {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::UnitZ()}};
  Eigen::Vector3d point;
  EXPECT_FALSE(IntersectRaysLeastSquares(rays, 2, &point));
}

}  // namespace
}  // namespace fishmocap
