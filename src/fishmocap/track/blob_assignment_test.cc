#include "fishmocap/track/blob_assignment.h"

#include <gtest/gtest.h>

#include <cmath>

#include "fishmocap/scene/scene.h"

namespace fishmocap {
namespace {

// A camera 1 m above a 40 × 30 cm tank, looking down through the water.
class BlobAssignmentTest : public ::testing::Test {
 protected:
  BlobAssignmentTest() : camera_(MakeCamera()) {}

  static RefractiveCamera MakeCamera() {
    Tank tank;
    tank.inner_size = Eigen::Vector3d(0.4, 0.3, 0.1);
    tank.water_level = 0.05;
    const Eigen::Matrix3d down = (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
    const Eigen::Vector3d center(0.2, 0.15, 1.0);
    return RefractiveCamera(PinholeCamera(640, 480, 500, 500, 319.5, 239.5),
                            Rigid3d(Eigen::Quaterniond(down), -(down * center)),
                            MakeInterface(tank, ViewThrough::kWaterSurface));
  }

  Eigen::Vector2d PixelOf(const Eigen::Vector3d& point) const {
    Eigen::Vector2d pixel;
    EXPECT_EQ(camera_.Project(point, RefractionMethod::kExact, &pixel), Visibility::kOk);
    return pixel;
  }

  // A square blob of side `size` pixels centred at `center`.
  void AddBlob(const Eigen::Vector2d& center, int size) {
    ObservedBlob blob;
    const int half = size / 2;
    blob.min_u = int(center.x()) - half;
    blob.max_u = int(center.x()) + half;
    blob.min_v = int(center.y()) - half;
    blob.max_v = int(center.y()) + half;
    for (int k = -half; k <= half; ++k) {
      blob.points.push_back(center + Eigen::Vector2d(k, -half));
      blob.points.push_back(center + Eigen::Vector2d(k, half));
      blob.points.push_back(center + Eigen::Vector2d(-half, k));
      blob.points.push_back(center + Eigen::Vector2d(half, k));
    }
    blob.area = size * size;
    blobs_.push_back(blob);
    association_.role.assign(1, std::vector<BlobRole>(blobs_.size(), BlobRole::kFish));
  }

  TrackBlobs AssignWithConfidence(const std::vector<std::optional<TrackPrediction>>& predictions,
                                  double fish_length = 0.02) {
    BlobAssignmentOptions options;
    options.fish_length = fish_length;
    const std::vector<BlobView> views = {{&camera_, &blobs_, true, {}}};
    return AssignTracksToBlobs(association_, views, predictions, options);
  }
  std::vector<std::vector<int>> Assign(const std::vector<std::optional<TrackPrediction>>& predictions) {
    return AssignWithConfidence(predictions).blob_of_view;
  }

  static TrackPrediction At(const Eigen::Vector3d& root, double sigma = 0.0) {
    return {root, sigma * sigma * Eigen::Matrix3d::Identity()};
  }

  RefractiveCamera camera_;
  std::vector<ObservedBlob> blobs_;
  BlobAssociation association_;
};

// Track 0 predicts between the two blobs, a little nearer blob 1; track 1
// predicts right at blob 1. Taken one track at a time, nearest first, both
// would sit on blob 1; assigned together, track 0 takes blob 0.
TEST_F(BlobAssignmentTest, AssignsGloballyNotGreedily) {
  const Eigen::Vector3d a(0.18, 0.15, 0.02), b(0.20, 0.15, 0.02);
  AddBlob(PixelOf(a), 9);
  AddBlob(PixelOf(b), 9);
  const TrackBlobs assigned = AssignWithConfidence({At(0.45 * a + 0.55 * b), At(b)});
  EXPECT_EQ(assigned.blob_of_view[0][0], 0);
  EXPECT_EQ(assigned.blob_of_view[1][0], 1);
  // Track 0's blob is farther than the other blob (and than track 1 from
  // it): no confidence. Track 1 sits on its blob: full confidence.
  EXPECT_EQ(assigned.identity_confidence[0], 0.0);
  EXPECT_NEAR(assigned.identity_confidence[1], 1.0, 1e-9);
}

// Identity confidence is 1 − d1 / d2 for the nearest competitor d2: a track
// a quarter of the way from its blob to the next has 1 − 1/3 = 2/3.
TEST_F(BlobAssignmentTest, IdentityConfidenceFollowsTheNearestCompetitor) {
  const Eigen::Vector3d a(0.18, 0.15, 0.02), b(0.19, 0.15, 0.02);
  AddBlob(PixelOf(a), 5);
  AddBlob(PixelOf(b), 5);
  const Eigen::Vector2d predicted_pixel = 0.75 * PixelOf(a) + 0.25 * PixelOf(b);
  // The root whose pixel is a quarter of the way (the projection is close to
  // linear over a centimetre: within 1 %).
  const TrackBlobs assigned = AssignWithConfidence({At(0.75 * a + 0.25 * b)});
  EXPECT_EQ(assigned.blob_of_view[0][0], 0);
  const double d1 = (predicted_pixel - PixelOf(a)).norm(), d2 = (predicted_pixel - PixelOf(b)).norm();
  EXPECT_NEAR(d1 / d2, 1.0 / 3, 0.01);
  EXPECT_NEAR(assigned.identity_confidence[0], 2.0 / 3, 0.02);
}

// A blob beyond the gate (a fish length plus 3σ of the prediction, in the
// image) is not followed: the track coasts rather than jumps. The same blob
// within a gate widened by a larger prediction σ is.
TEST_F(BlobAssignmentTest, DoesNotJumpBeyondTheGate) {
  const Eigen::Vector3d fish(0.10, 0.10, 0.02);
  AddBlob(PixelOf(fish), 9);
  const Eigen::Vector3d predicted = fish + Eigen::Vector3d(0.03, 0, 0);  // 1.5 fish lengths away
  EXPECT_EQ(Assign({At(predicted)})[0][0], -1);
  EXPECT_EQ(Assign({At(predicted, 0.01)})[0][0], 0);  // 3σ = 3 cm
  EXPECT_EQ(Assign({std::nullopt})[0][0], -1);        // no prediction: nothing
}

// Two tracks predict into one blob (merged fish) and no other blob is near:
// one is assigned, the other follows it too, for a joint fit. A third track
// predicting outside it, beyond its gate, follows nothing.
TEST_F(BlobAssignmentTest, TracksInsideOneBlobShareIt) {
  const Eigen::Vector3d center(0.2, 0.15, 0.02);
  AddBlob(PixelOf(center), 31);
  const TrackBlobs assigned =
      AssignWithConfidence({At(center + Eigen::Vector3d(-0.002, 0, 0)), At(center + Eigen::Vector3d(0.005, 0, 0)),
                            At(center + Eigen::Vector3d(0.0, 0.1, 0))});
  EXPECT_EQ(assigned.blob_of_view[0][0], 0);
  EXPECT_EQ(assigned.blob_of_view[1][0], 0);
  EXPECT_EQ(assigned.blob_of_view[2][0], -1);
  EXPECT_EQ(assigned.identity_confidence[0], 0.0);  // the blob is shared: the silhouette does not tell them apart
  EXPECT_EQ(assigned.identity_confidence[1], 0.0);
  EXPECT_TRUE(std::isnan(assigned.identity_confidence[2]));
}

// Blobs that are not fish (mirror images, unexplained) are never followed.
TEST_F(BlobAssignmentTest, FollowsOnlyFishBlobs) {
  const Eigen::Vector3d fish(0.2, 0.15, 0.02);
  AddBlob(PixelOf(fish), 9);
  association_.role[0][0] = BlobRole::kMirrorImage;
  EXPECT_EQ(Assign({At(fish)})[0][0], -1);
}

}  // namespace
}  // namespace fishmocap
