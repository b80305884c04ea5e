#include "fishmocap/pipeline/view_input.h"

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <random>
#include <thread>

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

// A noisy gray video of 30 frames with a bright square at square_left(n)
// (no square where it is negative).
std::filesystem::path WriteSquareVideo(const std::filesystem::path& path, const std::function<int(int)>& square_left) {
  std::mt19937 random(5);
  VideoWriter writer(path, kWidth, kHeight, 57.0);
  for (int n = 0; n < 30; ++n) {
    Image8 frame(kWidth, kHeight, 3);
    const int left = square_left(n);
    for (int v = 0; v < kHeight; ++v) {
      for (int u = 0; u < kWidth; ++u) {
        const bool square = left >= 0 && u >= left && u < left + kSquare && v >= 50 && v < 50 + kSquare;
        const uint8_t value = square ? 200 : static_cast<uint8_t>(60 + random() % 7);
        for (int c = 0; c < 3; ++c) frame.data[(size_t(v) * kWidth + u) * 3 + c] = value;
      }
    }
    writer.Write(frame);
  }
  return path;
}

ViewInput OpenSquareVideo(const std::filesystem::path& path) {
  ViewInputSpec spec;
  spec.camera = "front";
  spec.kind = InputKind::kVideo;
  spec.path = path;
  return ViewInput(spec, PinholeCamera(kWidth, kHeight, 200.0, 200.0, 79.5, 59.5), SegmentationOptions());
}

// The recording starts with 8 empty frames; then the square rests at one
// place for 18 of the 30 frames, so that a median of frames spread over the
// recording shows it there. The empty frames are found and learnt from: the
// resting square is segmented whole.
TEST(ViewInput, FishFreeFirstFramesAreFoundAndLearntFrom) {
  testing::TempDir dir;
  ViewInput input = OpenSquareVideo(WriteSquareVideo(dir / "late.mp4", [](int n) {
    return n < 8 ? -1 : n < 26 ? 40 : 40 + 4 * (n - 25);
  }));
  const int fish_free = input.PrepareBackground(/*empty_leading=*/0, /*samples=*/30);
  // Frames 1, 2, 3, 4 are tested, then 8 (found changed): 5 to 8.
  EXPECT_GE(fish_free, 5);
  EXPECT_LE(fish_free, 8);
  input.Start(fish_free, 30, /*keep_frames=*/false, {});
  for (int n = fish_free; n < 30; ++n) {
    const ViewFrame frame = input.Next();
    if (n < 8) {
      EXPECT_TRUE(frame.blobs.empty()) << n;
      continue;
    }
    ASSERT_FALSE(frame.blobs.empty()) << n;
    EXPECT_NEAR(frame.blobs[0].min_u, n < 26 ? 40 : 40 + 4 * (n - 25), 1) << n;
    EXPECT_NEAR(frame.blobs[0].area, kSquare * kSquare, kSquare) << n;
  }
}

// The square rests at the start for 10 frames, then swims off: its resting
// place differs from the first frames in every later frame, so they are not
// taken as the background (which would show the square's ghost there), and
// no frame is reported fish-free.
TEST(ViewInput, AFishRestingAtTheStartIsNotLearntAsBackground) {
  testing::TempDir dir;
  ViewInput input =
      OpenSquareVideo(WriteSquareVideo(dir / "rest.mp4", [](int n) { return n < 10 ? 20 : 20 + 5 * (n - 9); }));
  EXPECT_EQ(input.PrepareBackground(/*empty_leading=*/0, /*samples=*/30), 0);
  input.Start(0, 30, /*keep_frames=*/false, {});
  for (int n = 0; n < 30; ++n) {
    const ViewFrame frame = input.Next();
    if (n < 12) continue;                    // near its resting place (the spread median's)
    ASSERT_EQ(frame.blobs.size(), 1u) << n;  // no ghost at the resting place
    EXPECT_NEAR(frame.blobs[0].min_u, 20 + 5 * (n - 9), 1) << n;
  }
}

}  // namespace
}  // namespace fishmocap
