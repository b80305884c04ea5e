#include "fishmocap/camera/pinhole_camera.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using testing::Uniform;

const PinholeCamera::Distortion kFiveCoefficients = {-0.12, 0.05, 0.001, -0.0007, -0.01, 0, 0, 0};
const PinholeCamera::Distortion kRational = {0.3, -0.05, 0.0008, 0.0004, 0.002, 0.35, -0.04, 0.003};

TEST(PinholeCamera, Nominal) {
  // Without distortion a point projects to K (x/z, y/z); the principal point at
  // the image centre puts the optical axis on the centre of the middle pixel.
  const PinholeCamera camera(1920, 1080, 1400, 1410, 959.5, 539.5);
  const Eigen::Vector2d pixel = camera.ProjectDirection(Eigen::Vector3d(0.1, -0.2, 2.0));
  EXPECT_NEAR(pixel.x(), 1400 * 0.05 + 959.5, 1e-12);
  EXPECT_NEAR(pixel.y(), 1410 * -0.1 + 539.5, 1e-12);
  EXPECT_TRUE(camera.IsInImage({-0.5, -0.5}));
  EXPECT_TRUE(camera.IsInImage({1919.5, 1079.5}));
  EXPECT_FALSE(camera.IsInImage({-0.51, 3}));
  EXPECT_FALSE(camera.IsInImage({3, 1079.51}));
}

// OpenCV's projectPoints is an independent implementation of the same model.
void ExpectMatchesOpenCv(const PinholeCamera::Distortion& distortion, int num_coefficients) {
  const PinholeCamera camera(1920, 1080, 1400, 1380, 950, 545, distortion);
  const cv::Matx33d k(1400, 0, 950, 0, 1380, 545, 0, 0, 1);
  const std::vector<double> coefficients(distortion.begin(), distortion.begin() + num_coefficients);
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::Vector3d direction(Uniform(-0.6, 0.6), Uniform(-0.35, 0.35), 1.0);
    std::vector<cv::Point2d> projected;
    cv::projectPoints(std::vector<cv::Point3d>{{direction.x(), direction.y(), direction.z()}}, cv::Vec3d(0, 0, 0),
                      cv::Vec3d(0, 0, 0), k, coefficients, projected);
    const Eigen::Vector2d pixel = camera.ProjectDirection(direction);
    EXPECT_NEAR(pixel.x(), projected[0].x, 1e-9);
    EXPECT_NEAR(pixel.y(), projected[0].y, 1e-9);
  }
}

TEST(PinholeCamera, FiveCoefficientDistortionMatchesOpenCv) { ExpectMatchesOpenCv(kFiveCoefficients, 5); }
TEST(PinholeCamera, RationalDistortionMatchesOpenCv) { ExpectMatchesOpenCv(kRational, 8); }

TEST(PinholeCamera, UnprojectInvertsProject) {
  for (const auto& distortion : {kFiveCoefficients, kRational}) {
    const PinholeCamera camera(1920, 1080, 1400, 1380, 950, 545, distortion);
    for (int trial = 0; trial < 1000; ++trial) {
      const Eigen::Vector2d pixel(Uniform(-0.5, 1919.5), Uniform(-0.5, 1079.5));
      const std::optional<Eigen::Vector3d> direction = camera.UnprojectToDirection(pixel);
      ASSERT_TRUE(direction.has_value()) << pixel.transpose();
      EXPECT_NEAR(direction->norm(), 1.0, 1e-12);
      EXPECT_LT((camera.ProjectDirection(*direction) - pixel).norm(), 1e-9);
    }
  }
}

TEST(PinholeCamera, DistortionDomainExcludesFoldedRegion) {
  // Strong barrel distortion folds back beyond the radius where
  // d/dr [r (1 + k1 r^2)] = 0, i.e. r = 1/sqrt(-3 k1).
  const PinholeCamera camera(1920, 1080, 800, 800, 959.5, 539.5, {-0.3, 0, 0, 0, 0, 0, 0, 0});
  const double fold_radius = 1.0 / std::sqrt(0.9);
  EXPECT_TRUE(camera.IsInDistortionDomain({0.98 * fold_radius, 0.0}));
  EXPECT_FALSE(camera.IsInDistortionDomain({1.02 * fold_radius, 0.0}));
}

TEST(PinholeCamera, RejectsInvalidIntrinsics) {
  EXPECT_THROW(PinholeCamera(0, 1080, 1400, 1400, 0, 0), Error);
  EXPECT_THROW(PinholeCamera(1920, 1080, -1, 1400, 0, 0), Error);
}

}  // namespace
}  // namespace fishmocap
