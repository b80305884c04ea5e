#include "fishmocap/imaging/video_io.h"

#include <cstdlib>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

TEST(VideoIo, Nominal) {
  // H.264 is lossy: frames come back with their size, count and about their colour.
  testing::TempDir dir;
  {
    VideoWriter writer(dir / "clip.mp4", 64, 48, 57.0);
    for (int i = 0; i < 5; ++i) {
      Image8 frame(64, 48, 3);
      for (size_t p = 0; p < frame.data.size(); p += 3) frame.data[p] = static_cast<uint8_t>(40 * i);
      writer.Write(frame);
    }
  }
  VideoReader reader(dir / "clip.mp4");
  EXPECT_EQ(reader.width(), 64);
  EXPECT_EQ(reader.height(), 48);
  EXPECT_NEAR(reader.frames_per_second(), 57.0, 0.5);
  Image8 frame;
  int count = 0;
  while (reader.Read(&frame)) {
    EXPECT_NEAR(frame.At(32, 24, 0), 40 * count, 12) << "frame " << count;
    ++count;
  }
  EXPECT_EQ(count, 5);
}

TEST(VideoIo, MissingAndWrongSizedInputAreErrors) {
  testing::TempDir dir;
  EXPECT_THROW(VideoReader(dir / "none.mp4"), Error);
  testing::WriteFile(dir / "text.mp4", "not a video");
  EXPECT_THROW(VideoReader(dir / "text.mp4"), Error);
  VideoWriter writer(dir / "clip.mp4", 64, 48, 30.0);
  EXPECT_THROW(writer.Write(Image8(32, 32, 3)), Error);
}

}  // namespace
}  // namespace fishmocap
