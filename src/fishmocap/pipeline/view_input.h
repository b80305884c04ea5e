// One camera's input to a capture run: a folder of masks, a video or a folder
// of images, read (and, for videos and images, segmented) frame by frame in a
// thread of its own, ahead of the fit.
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "fishmocap/camera/pinhole_camera.h"
#include "fishmocap/imaging/frame_source.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/imaging/segmentation.h"

namespace fishmocap {

enum class InputKind { kMasks, kVideo, kImages };

struct ViewInputSpec {
  std::string camera;
  InputKind kind = InputKind::kMasks;
  std::filesystem::path path;
  int offset = 0;  // frames of the recording before the run's frame 0
};

// One frame of one view.
struct ViewFrame {
  FrameInput input = FrameInput::kEnded;
  std::vector<ObservedBlob> blobs;  // largest first
  bool whole_image = true;          // the blobs were searched for in the whole image (not in windows only)
  // Videos and images: the areas of the blobs dropped as too small for a fish
  // (Segmenter::last_small_blob_areas).
  std::vector<int> small_blob_areas;
  Image8 image;  // the input frame when kept (overlays); empty for masks
  double read_seconds = 0.0, segment_seconds = 0.0;
};

class ViewInput {
 public:
  // Opens the input and checks its frame size against the camera's. Throws
  // fishmocap::Error naming the flag, camera and file for a missing or empty
  // folder, an unreadable video, a size mismatch or a negative offset.
  ViewInput(const ViewInputSpec& spec, const PinholeCamera& camera, const SegmentationOptions& segmentation);
  ~ViewInput();

  const ViewInputSpec& spec() const { return spec_; }
  // Run frames the recording announces (its frames after the offset).
  int available_frames() const { return available_frames_; }
  double frames_per_second() const { return frames_per_second_; }
  // Videos and images: reads the background frames and returns how many of
  // the recording's first frames are fish-free background (not to be
  // tracked). With `empty_leading` > 0 they are its first `empty_leading`
  // frames, which the caller vouches for. With 0 they are found
  // (FindFishFreeStart): the frames from the start in which nothing changes,
  // when something then appears and nothing of them stays changed for the
  // rest of the recording; otherwise (0 returned) about `samples` frames
  // spread over the whole recording (FrameSource::ReadSpread: a video's
  // keyframes where it has enough). Decides whether colour frames are
  // segmented in colour or by their luma (SegmentationOptions::colour; auto
  // measures LumaForegroundShare and logs it: with empty_leading > 0 on
  // those frames, else on the spread samples, which show the fish, against
  // the background learnt). Throws when fewer than 3 background frames are
  // readable. Masks: returns 0.
  int PrepareBackground(int empty_leading, int samples);

  // The smallest blob (pixels, >= 1) that videos and images keep from the
  // next Start on (SegmentationOptions::min_blob_area).
  void SetMinimumBlobArea(int pixels);
  int minimum_blob_area() const { return segmentation_.min_blob_area; }

  // Starts the reader thread on run frames [first, last). With keep_frames the
  // frames are handed on (overlays); with a mask folder each segmentation is
  // written to mask_folder/%06d.png (run frame numbers).
  void Start(int first, int last, bool keep_frames, const std::filesystem::path& mask_folder);
  // The next frame in order; rethrows an error of the reader thread.
  ViewFrame Next();
  // Stops and joins the reader thread (also done by the destructor).
  void Stop();
  // Where the fish are in the last frame taken with Next() (pixel boxes; none:
  // no fish known): the reader segments the following frame in windows around
  // them (Segmenter::Focus). Thread-safe.
  //
  // Segmentation is deterministic, whatever the threads' timing: the reader
  // decodes ahead, but segments run frame n only once the focus of frame n-1
  // is decided, by Focus() after that frame's Next() or, without it, by the
  // next Next() (the windows then stay as they were).
  void Focus(const std::vector<Segmenter::PixelBox>& boxes);

 private:
  ViewFrame ReadFrame(int run_frame, bool keep_frames, const std::filesystem::path& mask_folder);
  // A new source of the video or image folder (not for masks).
  std::unique_ptr<FrameSource> OpenFrames() const;
  // PrepareBackground with empty_leading 0: the number n of fish-free first
  // frames, with their frames (at most `samples` + 1, evenly spaced, their
  // luma when `luma` is not null), their indices and their BackgroundModel
  // (`model`); or 0 when the recording does not start so. `spread` models
  // spread samples (at half size, HalveImage), whose noise thresholds judge a
  // change; `spread_frames` are the spread samples at recording indices
  // `spread_indices`. The frames are fish-free when, segmented at half size
  // against frame 0, frames 1, 2, 3 and then every 4th show no blob up to
  // frame n − 1 and a blob at the next frame tested (something appears;
  // n >= 3), and, segmented at half size against those frames' median, no
  // pixel is foreground in every one of up to 5 (at least 2) spread samples
  // after n (else something that was there left: a fish that rested at the
  // start and swam off). Reads at most kMaxFishFreeSearch frames.
  int FindFishFreeStart(int samples, const BackgroundModel& spread, const std::vector<Image8>& spread_frames,
                        const std::vector<int>& spread_indices, std::vector<Image8>* frames, std::vector<Image8>* luma,
                        std::vector<int>* kept_indices, std::optional<BackgroundModel>* model) const;

  ViewInputSpec spec_;
  int width_, height_;
  SegmentationOptions segmentation_;
  std::vector<std::filesystem::path> mask_files_;  // kMasks
  std::vector<Image8> background_frames_;          // kVideo, kImages
  bool luma_ = false;                              // frames are read and segmented as their luma (PrepareBackground)
  // The median method's model of background_frames_, built once for every Start.
  std::optional<BackgroundModel> median_model_;
  std::unique_ptr<FrameSource> source_;
  std::unique_ptr<Segmenter> segmenter_;
  Image8 frame_buffer_;       // the reader thread's decoded frame, reused (no per-frame allocation)
  int recording_frames_ = 0;  // announced by the recording
  int available_frames_ = 0;
  double frames_per_second_ = 0.0;

  struct Item {
    ViewFrame frame;
    std::exception_ptr error;
  };
  // Frames read ahead, at most kQueueCapacity; guarded by mutex_.
  std::deque<Item> queue_;
  bool stop_ = false;
  int first_frame_ = 0;  // of the running reader
  int taken_ = 0;        // frames taken with Next() since Start
  // The last run frame (counted from first_frame_) whose focus is decided, -1
  // for none, and that focus when Focus() decided it (focus_given_).
  int focus_decided_ = -1;
  bool focus_given_ = false;
  std::vector<Segmenter::PixelBox> focus_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::thread reader_;
};

}  // namespace fishmocap
