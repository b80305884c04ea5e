#include "fishmocap/io/results_csv.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

TEST(ResultsCsv, Nominal) {
  testing::TempDir dir;
  FishFrameParams row;
  row.frame = 12;
  row.fish = 1;
  row.pose.root_position = Eigen::Vector3d(0.1, 0.05, 0.07);
  row.pose.yaw = 0.5;
  row.pose.pitch = -0.1;
  row.pose.bend = {0.1, -0.2, 0.3};
  row.pose.scale = Eigen::Vector3d(1.01, 0.99, 1.0);
  row.rms_px = 0.42;
  row.iterations = 7;
  WriteParamsCsv(dir / "params.csv", {row});
  std::ifstream stream(dir / "params.csv");
  std::string header, line;
  std::getline(stream, header);
  std::getline(stream, line);
  EXPECT_EQ(header,
            "frame,fish,x,y,z,yaw_deg,pitch_deg,roll_deg,bend_0,bend_1,bend_2,scale_x,scale_y,scale_z,rms_px,"
            "iterations,status,sigma_x_mm,sigma_y_mm,sigma_z_mm,sigma_yaw_deg,sigma_pitch_deg");
  // Angles are degrees in the file: 0.5 rad = 28.6478898 degrees.
  EXPECT_EQ(line.substr(0, 35), "12,1,0.1,0.05,0.07,28.6478898,-5.72");
  const std::vector<FishFrameParams> read = ReadParamsCsv(dir / "params.csv");
  ASSERT_EQ(read.size(), 1u);
  EXPECT_NEAR(read[0].pose.yaw, 0.5, 1e-9);
  EXPECT_NEAR(read[0].pose.bend[2], 0.3, 1e-9);
  EXPECT_EQ(read[0].status, TrackStatus::kOk);
  EXPECT_EQ(read[0].iterations, 7);
  // Unknown uncertainties are empty fields and read back as unknown.
  EXPECT_EQ(line.substr(line.size() - 7), "ok,,,,,");
  EXPECT_TRUE(std::isnan(read[0].sigma.position.x()));
  EXPECT_TRUE(std::isnan(read[0].sigma.scale));
}

// σ columns in their file units (mm, degrees), sigma_scale only when known.
TEST(ResultsCsv, SigmasRoundTripInFileUnits) {
  testing::TempDir dir;
  FishFrameParams row;
  row.sigma.position = Eigen::Vector3d(1e-5, 2e-4, 3e-3);
  row.sigma.yaw = 0.01;
  row.sigma.pitch = 0.02;
  WriteParamsCsv(dir / "params.csv", {row});
  std::ifstream stream(dir / "params.csv");
  std::string header, line;
  std::getline(stream, header);
  std::getline(stream, line);
  EXPECT_EQ(header.find("sigma_scale"), std::string::npos);
  EXPECT_EQ(line.substr(line.find("ok,")), "ok,0.01,0.2,3,0.572957795,1.14591559");
  row.sigma.scale = 0.004;
  WriteParamsCsv(dir / "params.csv", {row, FishFrameParams{}});
  const std::vector<FishFrameParams> read = ReadParamsCsv(dir / "params.csv");
  ASSERT_EQ(read.size(), 2u);
  EXPECT_NEAR(read[0].sigma.position.z(), 3e-3, 1e-15);
  EXPECT_NEAR(read[0].sigma.yaw, 0.01, 1e-10);
  EXPECT_NEAR(read[0].sigma.scale, 0.004, 1e-15);
  EXPECT_TRUE(std::isnan(read[1].sigma.scale));
}

// identity_confidence is a column only when some row knows it, last.
TEST(ResultsCsv, IdentityConfidenceWhenKnown) {
  testing::TempDir dir;
  FishFrameParams known, unknown;
  known.identity_confidence = 0.25;
  WriteParamsCsv(dir / "params.csv", {known, unknown});
  std::ifstream stream(dir / "params.csv");
  std::string header;
  std::getline(stream, header);
  EXPECT_EQ(header.substr(header.size() - 36), ",sigma_pitch_deg,identity_confidence");
  const std::vector<FishFrameParams> read = ReadParamsCsv(dir / "params.csv");
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].identity_confidence, 0.25);
  EXPECT_TRUE(std::isnan(read[1].identity_confidence));
  WriteParamsCsv(dir / "params.csv", {unknown});
  std::ifstream again(dir / "params.csv");
  std::getline(again, header);
  EXPECT_EQ(header.find("identity_confidence"), std::string::npos);
}

// Readers find columns by name: other columns are ignored, the σ columns are
// optional, and a missing column is named.
TEST(ResultsCsv, ColumnsAreFoundByName) {
  testing::TempDir dir;
  testing::WriteFile(dir / "params.csv",
                     "frame,fish,x,y,z,yaw_deg,pitch_deg,roll_deg,bend_0,scale_x,scale_y,scale_z,rms_px,iterations,"
                     "status,note\n3,0,0.1,0.2,0.03,10,0,0,5,1,1,1,0,0,gt,hello\n");
  const std::vector<FishFrameParams> read = ReadParamsCsv(dir / "params.csv");
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].pose.bend.size(), 1u);
  EXPECT_EQ(read[0].status, TrackStatus::kGroundTruth);
  EXPECT_TRUE(std::isnan(read[0].sigma.position.y()));
  testing::WriteFile(dir / "bad.csv", "frame,fish,x,y,yaw_deg,pitch_deg,roll_deg,scale_x,scale_y,scale_z,rms_px,"
                                      "iterations,status\n");
  try {
    ReadParamsCsv(dir / "bad.csv");
    FAIL();
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("bad.csv:1: not a params.csv header (no column 'z')"), std::string::npos)
        << error.what();
  }
}

TEST(ResultsCsv, JointsRoundTrip) {
  testing::TempDir dir;
  WriteJointsCsv(dir / "joints.csv", {{3, 0, "caudal_3", Eigen::Vector3d(0.01, 0.02, 0.03)}});
  const std::vector<JointPosition> read = ReadJointsCsv(dir / "joints.csv");
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].joint, "caudal_3");
  EXPECT_NEAR(read[0].position.z(), 0.03, 1e-12);
}

TEST(ResultsCsv, BadRowsNameFileAndLine) {
  testing::TempDir dir;
  testing::WriteFile(dir / "joints.csv", "frame,fish,joint,x,y,z\n1,0,head,0.1,0.2,0.3\n2,0,head,0.1,oops,0.3\n");
  try {
    ReadJointsCsv(dir / "joints.csv");
    FAIL();
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("joints.csv:3: column y"), std::string::npos) << error.what();
  }
}

TEST(ResultsCsv, UnknownStatusNamesFileLineAndWord) {
  testing::TempDir dir;
  const std::string header =
      "frame,fish,x,y,z,yaw_deg,pitch_deg,roll_deg,scale_x,scale_y,scale_z,rms_px,iterations,status\n";
  testing::WriteFile(dir / "params.csv", header + "0,0,0,0,0,0,0,0,1,1,1,0,0,ok\n1,0,0,0,0,0,0,0,1,1,1,0,0,tracked\n");
  try {
    ReadParamsCsv(dir / "params.csv");
    FAIL();
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("params.csv:3:"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("'tracked' is not a status"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace fishmocap
