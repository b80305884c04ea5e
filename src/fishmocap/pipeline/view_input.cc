#include "fishmocap/pipeline/view_input.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

constexpr size_t kQueueCapacity = 6;  // frames a reader may run ahead of the fit
// FindFishFreeStart reads at most this many frames (10 s at 60 frames/s).
constexpr int kMaxFishFreeSearch = 600;

const char* FlagOf(InputKind kind) {
  switch (kind) {
    case InputKind::kMasks:
      return "--masks";
    case InputKind::kVideo:
      return "--video";
    case InputKind::kImages:
      return "--images";
  }
  return "?";
}

std::filesystem::path FrameFile(const std::filesystem::path& folder, int frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", frame);
  return folder / name;
}

}  // namespace

ViewInput::ViewInput(const ViewInputSpec& spec, const PinholeCamera& camera, const SegmentationOptions& segmentation)
    : spec_(spec), width_(camera.width()), height_(camera.height()), segmentation_(segmentation) {
  const std::string what = std::string(FlagOf(spec.kind)) + " " + spec.camera + "=" + spec.path.string();
  FISHMOCAP_CHECK(spec.offset >= 0) << "--offset " << spec.camera << ": must be >= 0, got " << spec.offset;
  int width = 0, height = 0, announced = 0;
  try {
    if (spec.kind == InputKind::kMasks) {
      mask_files_ = ListImageFiles(spec.path);
      const Image8 first = ReadImage(mask_files_.front(), 1);
      width = first.width;
      height = first.height;
      announced = static_cast<int>(mask_files_.size());
    } else {
      source_ = OpenFrames();
      width = source_->width();
      height = source_->height();
      announced = source_->announced_frames();
      frames_per_second_ = source_->frames_per_second();
    }
  } catch (const Error& error) {
    FISHMOCAP_THROW(what << ": " << error.what());
  }
  if (width != width_ || height != height_) {
    FISHMOCAP_THROW(what << ": frames are " << width << "x" << height << ", camera '" << spec.camera << "' is "
                         << width_ << "x" << height_ << " in the scene file");
  }
  recording_frames_ = announced;
  available_frames_ = std::max(0, announced - spec.offset);
}

ViewInput::~ViewInput() { Stop(); }

std::unique_ptr<FrameSource> ViewInput::OpenFrames() const {
  return spec_.kind == InputKind::kVideo ? FrameSource::OpenVideo(spec_.path) : FrameSource::OpenImages(spec_.path);
}

int ViewInput::PrepareBackground(int empty_leading, int samples) {
  if (spec_.kind == InputKind::kMasks) return 0;
  background_frames_.clear();
  std::unique_ptr<FrameSource> source = OpenFrames();
  const bool colour = source->channels() == 3;
  std::vector<Image8> luma_frames;
  std::vector<Image8>* luma = colour && segmentation_.colour == ColourUse::kAuto ? &luma_frames : nullptr;
  if (colour && segmentation_.colour == ColourUse::kLuma) source->set_channels(1);
  std::vector<int> indices;  // recording frame indices of the frames read
  if (empty_leading > 0) {
    for (int i = 0; i < empty_leading; ++i) {
      Image8 frame, frame_luma;
      if (source->Read(i, &frame, luma != nullptr ? &frame_luma : nullptr) != FrameInput::kOk) continue;
      background_frames_.push_back(std::move(frame));
      if (luma != nullptr) luma->push_back(std::move(frame_luma));
      indices.push_back(i);
    }
  } else {
    // Spread over the whole recording: the longer the span, the less time a
    // resting fish spends at any one pixel.
    indices = source->ReadSpread(samples, &background_frames_, luma);
  }
  const std::string what = std::string(FlagOf(spec_.kind)) + " " + spec_.camera + "=" + spec_.path.string();
  if (background_frames_.size() < 3) {
    FISHMOCAP_THROW(what << ": only " << background_frames_.size() << " background frames are readable (at least 3 "
                         << "are needed)");
  }
  std::optional<BackgroundModel> model;  // of background_frames_, when built already
  // The spread samples, when the background is learnt from the fish-free
  // frames found: their fish, against that background, decide colour or
  // brightness, as they do with no such frames.
  std::vector<Image8> spread_frames, spread_luma;
  if (empty_leading == 0) {
    // A fish that stays at a pixel in most of the spread samples (a short
    // recording, a slow fish) would be learnt as background there: fish-free
    // first frames, where the recording has them, show the background itself.
    // The search judges changes by the noise levels of a few spread samples,
    // at half size (FindFishFreeStart).
    constexpr size_t kNoiseSamples = 7;
    const size_t spread = background_frames_.size(), noise_samples = std::min(kNoiseSamples, spread);
    std::vector<Image8> noise_frames;
    for (size_t j = 0; j < noise_samples; ++j) {
      noise_frames.push_back(HalveImage(background_frames_[j * (spread - 1) / (noise_samples - 1)]));
    }
    const BackgroundModel noise = BackgroundModel::FromFrames(noise_frames, segmentation_.noise_sigmas);
    std::vector<Image8> leading, leading_luma;
    std::vector<int> leading_indices;
    std::optional<BackgroundModel> leading_model;
    empty_leading = FindFishFreeStart(samples, noise, background_frames_, indices, &leading,
                                      luma != nullptr ? &leading_luma : nullptr, &leading_indices, &leading_model);
    if (empty_leading > 0) {
      LogInfo(
          "camera '{}': nothing moves in its first {} frames, then something appears: the background is "
          "learnt from them, and they are not tracked (--empty-frames N says so instead)",
          spec_.camera, empty_leading);
      spread_frames = std::exchange(background_frames_, std::move(leading));
      if (luma != nullptr) spread_luma = std::exchange(*luma, std::move(leading_luma));
      indices = std::move(leading_indices);
      model = std::move(leading_model);  // built by the search
    }
    empty_leading = std::max(0, empty_leading - spec_.offset);  // run frames
  }
  LogDebug("{}: background from {} frames, {} to {}", what, indices.size(), indices.front(), indices.back());
  luma_ = !colour || segmentation_.colour == ColourUse::kLuma;
  median_model_.reset();
  if (segmentation_.method != BackgroundMethod::kMedian && luma == nullptr) return empty_leading;
  median_model_ =
      model ? std::move(*model) : BackgroundModel::FromFrames(background_frames_, segmentation_.noise_sigmas);
  if (luma != nullptr) {
    BackgroundModel luma_model = BackgroundModel::FromFrames(luma_frames, segmentation_.noise_sigmas);
    const double share = spread_frames.empty()
                             ? LumaForegroundShare(background_frames_, *median_model_, luma_frames, luma_model)
                             : LumaForegroundShare(spread_frames, *median_model_, spread_luma, luma_model);
    luma_ = share >= kLumaShareForLuma;
    LogInfo(
        "camera '{}': brightness shows {:.1f} % of what colour shows of the fish in the background frames: "
        "segmenting {} (--colour)",
        spec_.camera, 100.0 * share, luma_ ? "brightness" : "colour");
    if (luma_) {
      background_frames_ = std::move(luma_frames);
      median_model_ = std::move(luma_model);
    }
    if (segmentation_.method != BackgroundMethod::kMedian) median_model_.reset();
  }
  return empty_leading;
}

int ViewInput::FindFishFreeStart(int samples, const BackgroundModel& spread, const std::vector<Image8>& spread_frames,
                                 const std::vector<int>& spread_indices, std::vector<Image8>* frames,
                                 std::vector<Image8>* luma, std::vector<int>* kept_indices,
                                 std::optional<BackgroundModel>* model) const {
  std::unique_ptr<FrameSource> source = OpenFrames();
  source->set_channels(spread_frames.front().channels);
  // Frames are compared at half size: a quarter of the pixels to segment.
  SegmentationOptions whole = segmentation_;
  whole.method = BackgroundMethod::kMedian;
  whole.full_frame_every = 1;
  whole.min_blob_area = std::max(1, segmentation_.min_blob_area / 4);
  // Frames against frame 0, with the spread samples' noise levels: frames 1
  // to kEveryFrameUntil − 1, then every kTestEvery-th. fish_free ends after
  // the last frame found unchanged.
  constexpr int kEveryFrameUntil = 4, kTestEvery = 4;
  const int search = std::min(kMaxFishFreeSearch, recording_frames_ - 1);
  std::optional<Segmenter> against_first;
  int stride = 1;  // frames kept: every stride-th, at most `samples` + 1 of them
  int fish_free = 0;
  bool changed = false;
  Image8 frame, frame_luma;
  for (int i = 0; i < search && !changed; ++i) {
    if (source->Read(i, &frame, luma != nullptr ? &frame_luma : nullptr) != FrameInput::kOk) return 0;
    if (i == 0) {
      BackgroundModel first = spread;
      first.background = HalveImage(frame);
      against_first.emplace(whole, first);
      fish_free = 1;
    } else if (i < kEveryFrameUntil || i % kTestEvery == 0) {
      changed = !against_first->Segment(HalveImage(frame)).empty();
      if (!changed) fish_free = i + 1;
    }
    if (i % stride != 0 || changed) continue;
    frames->push_back(frame);
    if (luma != nullptr) luma->push_back(frame_luma);
    kept_indices->push_back(i);
    if (int(frames->size()) > samples) {  // keep every other one
      for (size_t k = 0; 2 * k < frames->size(); ++k) {
        (*frames)[k] = std::move((*frames)[2 * k]);
        if (luma != nullptr) (*luma)[k] = std::move((*luma)[2 * k]);
        (*kept_indices)[k] = (*kept_indices)[2 * k];
      }
      const size_t kept = (frames->size() + 1) / 2;
      frames->resize(kept);
      if (luma != nullptr) luma->resize(kept);
      kept_indices->resize(kept);
      stride *= 2;
    }
  }
  // Only the frames up to the last one found unchanged.
  while (!kept_indices->empty() && kept_indices->back() >= fish_free) {
    kept_indices->pop_back();
    frames->pop_back();
    if (luma != nullptr) luma->pop_back();
  }
  if (!changed || fish_free < 3 || frames->size() < 3) return 0;  // nothing appeared, or too soon to learn from
  // Something that was there in those frames and left is foreground against
  // them wherever it was, in every later spread sample (kLaterSamples of
  // them, evenly spaced, or all when fewer).
  constexpr size_t kLaterSamples = 5;
  std::vector<size_t> later;
  for (size_t k = 0; k < spread_frames.size(); ++k) {
    if (spread_indices[k] > fish_free) later.push_back(k);
  }
  // The fish itself is foreground in each of them, at another place in each
  // but rarely: so at least 2.
  if (later.size() < 2) return 0;
  std::vector<Image8> halves;
  for (const Image8& leading : *frames) halves.push_back(HalveImage(leading));
  Segmenter against_leading(whole, BackgroundModel::FromFrames(halves, segmentation_.noise_sigmas));
  Image8 always, mask;
  const size_t checked = std::min(kLaterSamples, later.size());
  for (size_t j = 0; j < checked; ++j) {
    against_leading.Segment(HalveImage(spread_frames[later[j * (later.size() - 1) / (checked - 1)]]), &mask);
    if (j == 0) {
      always = mask;
    } else {
      for (size_t p = 0; p < always.data.size(); ++p) always.data[p] &= mask.data[p];
    }
  }
  const int64_t always_foreground = std::count(always.data.begin(), always.data.end(), uint8_t{255});
  if (always_foreground >= whole.min_blob_area) {
    LogInfo(
        "camera '{}': nothing moves in its first {} frames, but {} pixels (at half size) differ from them in "
        "all {} later background samples checked: the background is learnt from samples spread over the "
        "recording",
        spec_.camera, fish_free, always_foreground, checked);
    return 0;
  }
  *model = BackgroundModel::FromFrames(*frames, segmentation_.noise_sigmas);
  return fish_free;
}

void ViewInput::SetMinimumBlobArea(int pixels) {
  FISHMOCAP_CHECK_GE(pixels, 1) << "the minimum blob area must be >= 1";
  segmentation_.min_blob_area = pixels;
}

void ViewInput::Start(int first, int last, bool keep_frames, const std::filesystem::path& mask_folder) {
  Stop();
  if (spec_.kind != InputKind::kMasks) {
    FISHMOCAP_CHECK(!background_frames_.empty()) << "PrepareBackground before Start";
    source_ = OpenFrames();
    if (luma_) source_->set_channels(1);
    segmenter_ = median_model_ ? std::make_unique<Segmenter>(segmentation_, *median_model_)
                               : std::make_unique<Segmenter>(segmentation_, background_frames_);
  }
  if (!mask_folder.empty()) {
    std::error_code error;
    std::filesystem::create_directories(mask_folder, error);
    if (error) FISHMOCAP_THROW(mask_folder.string() << ": cannot create the mask folder (" << error.message() << ")");
  }
  queue_.clear();
  stop_ = false;
  first_frame_ = first;
  taken_ = 0;
  focus_decided_ = -1;
  focus_given_ = false;
  focus_.clear();
  reader_ = std::thread([this, first, last, keep_frames, mask_folder] {
    for (int frame = first; frame < last; ++frame) {
      Item item;
      try {
        item.frame = ReadFrame(frame, keep_frames, mask_folder);
      } catch (...) {
        item.error = std::current_exception();
      }
      const bool failed = static_cast<bool>(item.error);
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [this] { return stop_ || queue_.size() < kQueueCapacity; });
      if (stop_) return;
      queue_.push_back(std::move(item));
      changed_.notify_all();
      if (failed) return;
    }
  });
}

ViewFrame ViewInput::Next() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (focus_decided_ < taken_ - 1) {  // the previous frame had no Focus(): windows unchanged
    focus_decided_ = taken_ - 1;
    focus_given_ = false;
    changed_.notify_all();
  }
  changed_.wait(lock, [this] { return !queue_.empty(); });
  Item item = std::move(queue_.front());
  queue_.pop_front();
  ++taken_;
  changed_.notify_all();
  if (item.error) std::rethrow_exception(item.error);
  return std::move(item.frame);
}

void ViewInput::Focus(const std::vector<Segmenter::PixelBox>& boxes) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    FISHMOCAP_CHECK_GE(taken_, 1) << "Focus before the first Next";
    focus_ = boxes;
    focus_given_ = true;
    focus_decided_ = taken_ - 1;
  }
  changed_.notify_all();
}

void ViewInput::Stop() {
  if (!reader_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  reader_.join();
}

ViewFrame ViewInput::ReadFrame(int run_frame, bool keep_frames, const std::filesystem::path& mask_folder) {
  ViewFrame result;
  const int index = run_frame + spec_.offset;
  Timer timer;
  if (spec_.kind == InputKind::kMasks) {
    if (index >= static_cast<int>(mask_files_.size())) return result;  // kEnded
    Image8 mask;
    try {
      mask = ReadImage(mask_files_[index], 1);
    } catch (const Error& error) {
      LogWarning("{} (camera {}, frame {}): {}", mask_files_[index].string(), spec_.camera, run_frame, error.what());
      result.input = FrameInput::kUnreadable;
      return result;
    }
    if (mask.width != width_ || mask.height != height_) {
      LogWarning("{}: the mask is {}x{}, camera '{}' is {}x{}; frame {} is skipped in this view",
                 mask_files_[index].string(), mask.width, mask.height, spec_.camera, width_, height_, run_frame);
      result.input = FrameInput::kUnreadable;
      return result;
    }
    result.read_seconds = timer.ElapsedSeconds();
    timer.Restart();
    result.blobs = ExtractObservedContours(mask.data.data(), mask.width, mask.height);
    result.segment_seconds = timer.ElapsedSeconds();
    result.input = FrameInput::kOk;
    return result;
  }
  result.input = source_->Read(index, &frame_buffer_);
  result.read_seconds = timer.ElapsedSeconds();
  if (result.input != FrameInput::kOk) {
    if (result.input != FrameInput::kEnded) {
      LogWarning("{} (camera {}): frame {} is {}", source_->description(), spec_.camera, run_frame,
                 FrameInputName(result.input));
    }
    return result;
  }
  {
    // Wait for the previous frame's focus (see Focus); Stop() ends the wait.
    std::unique_lock<std::mutex> lock(mutex_);
    const int previous = run_frame - first_frame_ - 1;
    changed_.wait(lock, [this, previous] { return stop_ || focus_decided_ >= previous; });
    if (stop_) return result;
    if (previous >= 0 && focus_given_) segmenter_->Focus(focus_);
  }
  timer.Restart();
  Image8 mask;
  result.blobs = segmenter_->Segment(frame_buffer_, mask_folder.empty() ? nullptr : &mask);
  result.whole_image = segmenter_->last_segmented_pixels() >= int64_t(frame_buffer_.width) * frame_buffer_.height;
  result.small_blob_areas = segmenter_->last_small_blob_areas();
  result.segment_seconds = timer.ElapsedSeconds();
  if (!mask_folder.empty()) WriteImage(FrameFile(mask_folder, run_frame), mask);
  if (keep_frames) result.image = frame_buffer_;
  return result;
}

}  // namespace fishmocap
