#include "fishmocap/pipeline/view_input.h"

#include <chrono>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "fishmocap/imaging/video_io.h"
#include "fishmocap/testing/test_utils.h"

namespace fishmocap {
namespace {

constexpr int kWidth = 160, kHeight = 120, kFrames = 24, kSquare = 12;

int SquareLeft(int frame) { return 20 + 4 * frame; }

// A noisy gray background with a bright square moving right.
std::filesystem::path WriteMovingSquare(const std::filesystem::path& path) {
  std::mt19937 random(3);
  VideoWriter writer(path, kWidth, kHeight, 57.0);
  for (int n = 0; n < kFrames; ++n) {
    Image8 frame(kWidth, kHeight, 3);
    for (int v = 0; v < kHeight; ++v) {
      for (int u = 0; u < kWidth; ++u) {
        const bool square = u >= SquareLeft(n) && u < SquareLeft(n) + kSquare && v >= 50 && v < 50 + kSquare;
        const uint8_t value = square ? 200 : static_cast<uint8_t>(60 + random() % 7);
        for (int c = 0; c < 3; ++c) frame.data[(size_t(v) * kWidth + u) * 3 + c] = value;
      }
    }
    writer.Write(frame);
  }
  return path;
}

// The reader thread runs ahead of the consumer, but each frame is segmented
// with the focus given for the frame before it, however slow the consumer:
// a focus on the square gives a windowed search, an empty focus a search of
// the whole image.
TEST(ViewInput, EachFrameIsSegmentedWithThePreviousFramesFocus) {
  testing::TempDir dir;
  ViewInputSpec spec;
  spec.camera = "front";
  spec.kind = InputKind::kVideo;
  spec.path = WriteMovingSquare(dir / "square.mp4");
  ViewInput input(spec, PinholeCamera(kWidth, kHeight, 200.0, 200.0, 79.5, 59.5), SegmentationOptions());
  input.PrepareBackground(/*empty_leading=*/0, /*samples=*/kFrames);
  input.Start(0, kFrames, /*keep_frames=*/false, {});
  for (int n = 0; n < kFrames; ++n) {
    const ViewFrame frame = input.Next();
    ASSERT_EQ(frame.input, FrameInput::kOk) << n;
    ASSERT_FALSE(frame.blobs.empty()) << n;  // largest first: the square
    EXPECT_NEAR(frame.blobs[0].min_u, SquareLeft(n), 1) << n;
    if (n > 0) {
      EXPECT_EQ(frame.whole_image, n % 2 == 0) << "frame " << n;  // the focus of frame n - 1
    }
    // Give the reader time to run ahead before the focus is given.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (n % 2 == 0) {
      const ObservedBlob& blob = frame.blobs[0];
      input.Focus({{blob.min_u, blob.min_v, blob.max_u, blob.max_v}});
    } else {
      input.Focus({});
    }
  }
  input.Stop();
}

}  // namespace
}  // namespace fishmocap
