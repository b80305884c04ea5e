#include "fishmocap/imaging/frame_source.h"

#include <cstdlib>
#include <fstream>

#include <gmock/gmock.h>
#include <opencv2/imgcodecs.hpp>
#include <gtest/gtest.h>

#include "fishmocap/imaging/video_io.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr int kWidth = 160, kHeight = 96;

// Frame n has mean level 20 + 8 n, so that a decoded frame tells its own
// index despite compression, plus a zero-mean pattern of its own, so that
// every frame takes a similar share of the file. Red is kTint above the mean
// and blue kTint below, so that the channel order shows.
constexpr int kTint = 12;
Image8 NumberedFrame(int n) {
  Image8 frame(kWidth, kHeight, 3);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const int pattern = ((u / 4 + v / 4 + n) % 2) ? 6 : -6;
      for (int c = 0; c < 3; ++c) frame.At(u, v, c) = static_cast<uint8_t>(20 + 8 * n + pattern + kTint * (1 - c));
    }
  }
  return frame;
}

int IndexOf(const Image8& frame) {
  double sum = 0;
  for (uint8_t value : frame.data) sum += value;
  return static_cast<int>(std::lround((sum / frame.data.size() - 20.0) / 8.0));
}

double ChannelMean(const Image8& frame, int channel) {
  double sum = 0;
  for (size_t i = channel; i < frame.data.size(); i += frame.channels) sum += frame.data[i];
  return sum / (frame.data.size() / frame.channels);
}

std::filesystem::path WriteNumberedVideo(const std::filesystem::path& path, int frames) {
  VideoWriter writer(path, kWidth, kHeight, 57.0);
  for (int n = 0; n < frames; ++n) writer.Write(NumberedFrame(n));
  writer.Close();
  return path;
}

int RunShell(const std::string& command) { return std::system((command + " > /dev/null 2>&1").c_str()); }

class FrameSourceTest : public ::testing::Test {
 protected:
  testing::TempDir temp_;
  const std::filesystem::path& dir_ = temp_.path();
};

TEST_F(FrameSourceTest, VideoFramesKeepTheirIndicesAndSize) {
  const auto source = FrameSource::OpenVideo(WriteNumberedVideo(dir_ / "video.mp4", 20));
  EXPECT_EQ(source->width(), kWidth);
  EXPECT_EQ(source->height(), kHeight);
  EXPECT_NEAR(source->frames_per_second(), 57.0, 1e-6);
  EXPECT_EQ(source->announced_frames(), 20);
  Image8 frame;
  for (int n : {0, 1, 2, 5, 11, 19}) {  // skipping frames decodes and discards them
    ASSERT_EQ(source->Read(n, &frame), FrameInput::kOk) << n;
    EXPECT_EQ(frame.channels, 3);
    EXPECT_EQ(IndexOf(frame), n);
    EXPECT_NEAR(ChannelMean(frame, 0) - ChannelMean(frame, 2), 2 * kTint, 4.0) << "RGB order, frame " << n;
  }
  EXPECT_EQ(source->Read(20, &frame), FrameInput::kEnded);
  EXPECT_THROW(source->Read(3, &frame), Error);  // indices must not decrease
}

TEST_F(FrameSourceTest, DroppedFramesAreFoundFromTimestamps) {
  WriteNumberedVideo(dir_ / "full.mp4", 20);
  // Remove frames 5 and 6 but keep every other frame's timestamp, as a
  // recorder that drops frames does.
  ASSERT_EQ(RunShell("ffmpeg -y -i " + (dir_ / "full.mp4").string() +
                " -vf \"select='not(between(n\\,5\\,6))'\" -fps_mode passthrough -c:v libx264 " +
                (dir_ / "dropped.mp4").string()),
            0);
  const auto source = FrameSource::OpenVideo(dir_ / "dropped.mp4");
  Image8 frame;
  for (int n = 0; n < 20; ++n) {
    const FrameInput input = source->Read(n, &frame);
    if (n == 5 || n == 6) {
      EXPECT_EQ(input, FrameInput::kDropped) << n;
    } else {
      ASSERT_EQ(input, FrameInput::kOk) << n;
      EXPECT_EQ(IndexOf(frame), n);
    }
  }
}

TEST_F(FrameSourceTest, TruncatedVideoDeliversWhatIsReadableThenEnds) {
  WriteNumberedVideo(dir_ / "full.mp4", 40);
  // A stream format without an index at the end, cut at half its size.
  ASSERT_EQ(RunShell("ffmpeg -y -i " + (dir_ / "full.mp4").string() + " -c copy " + (dir_ / "full.mkv").string()), 0);
  const auto size = std::filesystem::file_size(dir_ / "full.mkv");
  std::filesystem::copy_file(dir_ / "full.mkv", dir_ / "cut.mkv");
  std::filesystem::resize_file(dir_ / "cut.mkv", size / 2);
  const auto source = FrameSource::OpenVideo(dir_ / "cut.mkv");
  Image8 frame;
  int readable = 0;
  for (int n = 0; n < 40; ++n) {
    const FrameInput input = source->Read(n, &frame);
    if (input == FrameInput::kOk) {
      EXPECT_EQ(IndexOf(frame), n);
      ++readable;
    } else {
      EXPECT_EQ(input, FrameInput::kEnded) << n;
    }
  }
  EXPECT_GT(readable, 5);
  EXPECT_LT(readable, 40);
}

// The luma of a video is its decoder's Y plane exactly: against the Y plane
// that the ffmpeg program writes as raw YUV 4:2:0. Its colour is within a
// level or two of the ffmpeg program's own RGB conversion. For a width that
// is a multiple of 32 pixels and for one that is not (which swscale must not
// write past: ASan checks it).
TEST_F(FrameSourceTest, LumaIsTheYPlaneAndColourMatchesFfmpeg) {
  const auto full = WriteNumberedVideo(dir_ / "video.mp4", 6);
  ASSERT_EQ(RunShell("ffmpeg -y -i " + full.string() + " -vf crop=150:" + std::to_string(kHeight) + ":0:0 " +
                     (dir_ / "narrow.mp4").string()),
            0);
  for (const auto& [video, width] : {std::pair{full, kWidth}, std::pair{dir_ / "narrow.mp4", 150}}) {
    ASSERT_EQ(RunShell("ffmpeg -y -i " + video.string() + " -f rawvideo -pix_fmt yuv420p " + (dir_ / "yuv").string()), 0);
    ASSERT_EQ(RunShell("ffmpeg -y -i " + video.string() + " -f rawvideo -pix_fmt rgb24 " + (dir_ / "rgb").string()), 0);
    std::ifstream yuv(dir_ / "yuv", std::ios::binary), rgb(dir_ / "rgb", std::ios::binary);
    const auto source = FrameSource::OpenVideo(video);
    ASSERT_EQ(source->width(), width);
    Image8 frame, luma;
    for (int n = 0; n < 6; ++n) {
      std::vector<uint8_t> y_plane(size_t(width) * kHeight), chroma(size_t(width) * kHeight / 2),
          expected_rgb(size_t(width) * kHeight * 3);
      yuv.read(reinterpret_cast<char*>(y_plane.data()), std::streamsize(y_plane.size()));
      yuv.read(reinterpret_cast<char*>(chroma.data()), std::streamsize(chroma.size()));
      rgb.read(reinterpret_cast<char*>(expected_rgb.data()), std::streamsize(expected_rgb.size()));
      ASSERT_TRUE(yuv && rgb) << n;
      if (n == 5) {  // read as luma from here on: the same Y plane
        source->set_channels(1);
        ASSERT_EQ(source->Read(n, &frame), FrameInput::kOk);
        EXPECT_EQ(frame.channels, 1);
        EXPECT_EQ(frame.data, y_plane);
        break;
      }
      ASSERT_EQ(source->Read(n, &frame, &luma), FrameInput::kOk) << n;
      EXPECT_EQ(luma.channels, 1);
      EXPECT_EQ(luma.data, y_plane) << "frame " << n << ", width " << width;
      ASSERT_EQ(frame.data.size(), expected_rgb.size());
      int worst = 0;
      for (size_t i = 0; i < expected_rgb.size(); ++i) worst = std::max(worst, std::abs(frame.data[i] - expected_rgb[i]));
      EXPECT_LE(worst, 3) << "frame " << n << ", width " << width;
    }
  }
}

// Background samples: a video with a keyframe every 5 frames gives keyframes
// spread over it (each its own frame); one with a single keyframe decodes
// in order, without the frames nothing references, and keeps the first
// decoded frame at or after each spread index (x264's B-frames come in runs
// of at most 3).
TEST_F(FrameSourceTest, SpreadSamplesAreKeyframesWhereTheVideoHasThem) {
  const auto video = WriteNumberedVideo(dir_ / "video.mp4", 30);
  ASSERT_EQ(RunShell("ffmpeg -y -i " + video.string() + " -c:v libx264 -g 5 -keyint_min 5 -sc_threshold 0 " +
                     (dir_ / "keyframes.mp4").string()),
            0);
  ASSERT_EQ(RunShell("ffmpeg -y -i " + video.string() + " -c:v libx264 -g 300 -sc_threshold 0 " +
                     (dir_ / "one_keyframe.mp4").string()),
            0);
  std::vector<Image8> frames, luma;
  const std::vector<int> keyframes = FrameSource::OpenVideo(dir_ / "keyframes.mp4")->ReadSpread(4, &frames, &luma);
  ASSERT_EQ(keyframes.size(), 4u);
  ASSERT_EQ(frames.size(), 4u);
  ASSERT_EQ(luma.size(), 4u);
  for (size_t i = 0; i < keyframes.size(); ++i) {
    EXPECT_EQ(keyframes[i] % 5, 0) << keyframes[i];
    EXPECT_EQ(IndexOf(frames[i]), keyframes[i]);
    EXPECT_EQ(luma[i].channels, 1);
    if (i > 0) EXPECT_GE(keyframes[i] - keyframes[i - 1], 5);
  }
  EXPECT_GE(keyframes.back(), 20) << "spread over the video";
  frames.clear();
  const std::vector<int> spread = FrameSource::OpenVideo(dir_ / "one_keyframe.mp4")->ReadSpread(3, &frames, nullptr);
  ASSERT_EQ(spread.size(), 3u);
  ASSERT_EQ(frames.size(), 3u);
  const int targets[] = {5, 15, 25};
  for (size_t i = 0; i < spread.size(); ++i) {
    EXPECT_GE(spread[i], targets[i]);
    EXPECT_LE(spread[i], targets[i] + 3);
    EXPECT_EQ(IndexOf(frames[i]), spread[i]);
  }
}

TEST_F(FrameSourceTest, MissingOrBrokenVideosThrowNamingTheFile) {
  EXPECT_THAT([&] { FrameSource::OpenVideo(dir_ / "missing.mp4"); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("missing.mp4: no such video file")));
  std::ofstream(dir_ / "text.mp4") << "not a video\n";
  EXPECT_THAT([&] { FrameSource::OpenVideo(dir_ / "text.mp4"); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("text.mp4")));
}

TEST_F(FrameSourceTest, ImageFoldersScale16BitDataByItsRangeAndSkipUnreadableFiles) {
  std::filesystem::create_directories(dir_ / "images");
  // 12-bit data in 16-bit PNGs: the first image's maximum 4095 sets the range,
  // so 4095 maps to 255 and 2048 to 128.
  cv::Mat first(8, 16, CV_16UC1, cv::Scalar(2048));
  first.at<uint16_t>(0, 0) = 4095;
  ASSERT_TRUE(cv::imwrite((dir_ / "images" / "frame0.png").string(), first));
  std::ofstream(dir_ / "images" / "frame1.png") << "broken";
  ASSERT_TRUE(cv::imwrite((dir_ / "images" / "frame2.png").string(), first));
  const auto source = FrameSource::OpenImages(dir_ / "images");
  EXPECT_EQ(source->announced_frames(), 3);
  Image8 frame;
  ASSERT_EQ(source->Read(0, &frame), FrameInput::kOk);
  EXPECT_EQ(frame.width, 16);
  EXPECT_EQ(frame.At(0, 0), 255);
  EXPECT_EQ(frame.At(5, 5), 128);
  EXPECT_EQ(source->Read(1, &frame), FrameInput::kUnreadable);
  EXPECT_EQ(source->Read(2, &frame), FrameInput::kOk);
  EXPECT_EQ(source->Read(3, &frame), FrameInput::kEnded);
  EXPECT_THAT([&] { FrameSource::OpenImages(dir_ / "nothing"); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("nothing: no such folder")));
}

// 16-bit colour with alpha: the range comes from the colour channels, not
// from the (opaque, 65535) alpha.
TEST_F(FrameSourceTest, SixteenBitColourIsScaledByItsColourRange) {
  std::filesystem::create_directories(dir_ / "rgba16");
  cv::Mat first(4, 6, CV_16UC4, cv::Scalar(1024, 2048, 4095, 65535));  // B, G, R, alpha: 12-bit data
  ASSERT_TRUE(cv::imwrite((dir_ / "rgba16" / "a.png").string(), first));
  const auto source = FrameSource::OpenImages(dir_ / "rgba16");
  EXPECT_EQ(source->channels(), 3);
  Image8 frame;
  ASSERT_EQ(source->Read(0, &frame), FrameInput::kOk);
  EXPECT_EQ(std::vector<int>({frame.At(1, 1, 0), frame.At(1, 1, 1), frame.At(1, 1, 2)}), std::vector<int>({255, 128, 64}));
}

// A folder has its first image's channels: later gray images become RGB and
// colour ones (with alpha too) gray, in RGB order, alpha dropped.
TEST_F(FrameSourceTest, ImageFoldersKeepTheFirstImagesChannels) {
  const cv::Mat bgr(4, 6, CV_8UC3, cv::Scalar(30, 90, 200));  // B, G, R
  const cv::Mat bgra(4, 6, CV_8UC4, cv::Scalar(30, 90, 200, 17));
  const cv::Mat gray(4, 6, CV_8UC1, cv::Scalar(77));
  const uint8_t luma = static_cast<uint8_t>(std::lround(0.299 * 200 + 0.587 * 90 + 0.114 * 30));
  for (const std::string folder : {"colour", "gray"}) {
    std::filesystem::create_directories(dir_ / folder);
    ASSERT_TRUE(cv::imwrite((dir_ / folder / "a.png").string(), folder == "colour" ? bgr : gray));
    ASSERT_TRUE(cv::imwrite((dir_ / folder / "b.png").string(), folder == "colour" ? gray : bgr));
    ASSERT_TRUE(cv::imwrite((dir_ / folder / "c.png").string(), bgra));
    const auto source = FrameSource::OpenImages(dir_ / folder);
    Image8 frame;
    if (folder == "colour") {
      EXPECT_EQ(source->channels(), 3);
      ASSERT_EQ(source->Read(0, &frame), FrameInput::kOk);
      EXPECT_EQ(frame.channels, 3);
      EXPECT_EQ(std::vector<int>({frame.At(1, 1, 0), frame.At(1, 1, 1), frame.At(1, 1, 2)}), std::vector<int>({200, 90, 30}));
      ASSERT_EQ(source->Read(1, &frame), FrameInput::kOk);
      EXPECT_EQ(std::vector<int>({frame.At(1, 1, 0), frame.At(1, 1, 1), frame.At(1, 1, 2)}), std::vector<int>({77, 77, 77}));
      ASSERT_EQ(source->Read(2, &frame), FrameInput::kOk);
      EXPECT_EQ(std::vector<int>({frame.At(1, 1, 0), frame.At(1, 1, 1), frame.At(1, 1, 2)}), std::vector<int>({200, 90, 30}));
    } else {
      EXPECT_EQ(source->channels(), 1);
      ASSERT_EQ(source->Read(0, &frame), FrameInput::kOk);
      EXPECT_EQ(frame.channels, 1);
      EXPECT_EQ(frame.At(1, 1), 77);
      ASSERT_EQ(source->Read(1, &frame), FrameInput::kOk);
      EXPECT_NEAR(frame.At(1, 1), luma, 1);
      ASSERT_EQ(source->Read(2, &frame), FrameInput::kOk);
      EXPECT_EQ(frame.channels, 1);
      EXPECT_NEAR(frame.At(1, 1), luma, 1);
    }
  }
}

}  // namespace
}  // namespace fishmocap
