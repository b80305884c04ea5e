#include "fishmocap/imaging/video_io.h"

#include <opencv2/videoio.hpp>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

TEST(VideoIo, Nominal) {
  // H.264 is lossy: frames come back, read by OpenCV directly, with their size,
  // count, rate and about their colour (red stays red: RGB in, BGR in OpenCV).
  testing::TempDir dir;
  {
    VideoWriter writer(dir / "clip.mp4", 64, 48, 57.0);
    for (int i = 0; i < 5; ++i) {
      Image8 frame(64, 48, 3);
      for (size_t p = 0; p < frame.data.size(); p += 3) frame.data[p] = static_cast<uint8_t>(40 * i);
      writer.Write(frame);
    }
  }
  cv::VideoCapture capture((dir / "clip.mp4").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(capture.isOpened());
  EXPECT_NEAR(capture.get(cv::CAP_PROP_FPS), 57.0, 0.5);
  cv::Mat bgr;
  int count = 0;
  while (capture.read(bgr)) {
    ASSERT_EQ(bgr.cols, 64);
    ASSERT_EQ(bgr.rows, 48);
    const cv::Vec3b pixel = bgr.at<cv::Vec3b>(24, 32);
    EXPECT_NEAR(pixel[2], 40 * count, 12) << "frame " << count;
    EXPECT_NEAR(pixel[0], 0, 12) << "frame " << count;
    ++count;
  }
  EXPECT_EQ(count, 5);
}

TEST(VideoIo, WrongSizedFramesAreErrors) {
  testing::TempDir dir;
  VideoWriter writer(dir / "clip.mp4", 64, 48, 30.0);
  EXPECT_THROW(writer.Write(Image8(32, 32, 3)), Error);
}

}  // namespace
}  // namespace fishmocap
