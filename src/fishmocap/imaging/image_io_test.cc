#include "fishmocap/imaging/image_io.h"

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

TEST(ImageIo, Nominal) {
  testing::TempDir dir;
  Image8 gray(7, 5, 1);
  for (size_t i = 0; i < gray.data.size(); ++i) gray.data[i] = static_cast<uint8_t>(i * 7);
  WriteImage(dir / "gray.png", gray);
  const Image8 read = ReadImage(dir / "gray.png", 1);
  EXPECT_EQ(read.width, 7);
  EXPECT_EQ(read.height, 5);
  EXPECT_EQ(read.data, gray.data);
}

TEST(ImageIo, RgbKeepsChannelOrder) {
  testing::TempDir dir;
  Image8 rgb(2, 1, 3);
  rgb.At(0, 0, 0) = 255;  // a red pixel
  rgb.At(1, 0, 2) = 255;  // a blue pixel
  WriteImage(dir / "rgb.png", rgb);
  const Image8 read = ReadImage(dir / "rgb.png", 3);
  EXPECT_EQ(read.data, rgb.data);
}

TEST(ImageIo, MissingAndUnreadableFilesNameTheFile) {
  testing::TempDir dir;
  EXPECT_THROW(ReadImage(dir / "none.png", 1), Error);
  testing::WriteFile(dir / "text.png", "not an image");
  try {
    ReadImage(dir / "text.png", 1);
    FAIL();
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("text.png"), std::string::npos);
  }
}

// Each pixel of the halved image is the mean of its 2 × 2 block, rounded,
// channel by channel; an odd last row and column are dropped.
TEST(ImageIo, HalveImageAveragesEachBlock) {
  Image8 image(5, 3, 3);
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 5; ++u) {
      for (int c = 0; c < 3; ++c) image.At(u, v, c) = uint8_t(10 * u + 50 * v + c);
    }
  }
  const Image8 half = HalveImage(image);
  ASSERT_EQ(half.width, 2);
  ASSERT_EQ(half.height, 1);
  ASSERT_EQ(half.channels, 3);
  for (int u = 0; u < 2; ++u) {
    for (int c = 0; c < 3; ++c) {
      // (10·2u + 10·(2u+1)) / 2 + (0 + 50) / 2 + c = 20u + 5 + 25 + c.
      EXPECT_EQ(half.At(u, 0, c), 20 * u + 30 + c) << u << " " << c;
    }
  }
  Image8 odd(1, 1, 1, 7);
  EXPECT_EQ(HalveImage(odd).width, 0);
}

}  // namespace
}  // namespace fishmocap
