#include "fishmocap/imaging/frame_source.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fishmocap/util/check.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

namespace fishmocap {
namespace {

// Sizes `frame` for width × height × channels (reusing its buffer when the
// size fits) and returns a cv::Mat over its pixels.
cv::Mat Fit(int width, int height, int channels, Image8* frame) {
  if (frame->width != width || frame->height != height || frame->channels != channels) {
    *frame = Image8(width, height, channels);
  }
  return cv::Mat(height, width, CV_8UC(channels), frame->data.data());
}

// libavformat/libavcodec objects, freed with their own functions.
struct FormatCloser {
  void operator()(AVFormatContext* format) const { avformat_close_input(&format); }
};
struct CodecFreer {
  void operator()(AVCodecContext* codec) const { avcodec_free_context(&codec); }
};
struct PacketFreer {
  void operator()(AVPacket* packet) const { av_packet_free(&packet); }
};
struct FrameFreer {
  void operator()(AVFrame* frame) const { av_frame_free(&frame); }
};
struct ScalerFreer {
  void operator()(SwsContext* scaler) const { sws_freeContext(scaler); }
};

// Whether `format`'s first plane is 8-bit luma, one byte per pixel (planar
// and semi-planar YUV, gray): its rows are the frame's luma as they are.
bool HasLumaPlane(AVPixelFormat format) {
  const AVPixFmtDescriptor* descriptor = av_pix_fmt_desc_get(format);
  return descriptor != nullptr && !(descriptor->flags & (AV_PIX_FMT_FLAG_RGB | AV_PIX_FMT_FLAG_PAL)) &&
         descriptor->comp[0].plane == 0 && descriptor->comp[0].depth == 8 && descriptor->comp[0].step == 1 &&
         descriptor->comp[0].offset == 0;
}

// min(count, end) indices in [0, end) spread evenly, increasing: the middle
// of as many equal parts (end >= 1, count >= 1).
std::vector<int> SpreadIndices(int count, int end) {
  const int num = std::min(count, end);
  std::vector<int> indices;
  for (int i = 0; i < num; ++i) indices.push_back(static_cast<int>(end * (i + 0.5) / num));
  return indices;
}

// A minimum of keyframes for ReadSpread to sample keyframes only: a median
// background needs at least 3 frames.
constexpr int kMinSpreadKeyframes = 3;

class VideoFrameSource : public FrameSource {
 public:
  explicit VideoFrameSource(const std::filesystem::path& file) : file_(file) {
    description_ = "video " + file.string();
    if (!std::filesystem::is_regular_file(file)) FISHMOCAP_THROW(file.string() << ": no such video file");
    AVFormatContext* format = nullptr;
    if (avformat_open_input(&format, file.c_str(), nullptr, nullptr) < 0) {
      FISHMOCAP_THROW(file.string() << ": not a video that FFmpeg can open");
    }
    format_.reset(format);
    if (avformat_find_stream_info(format_.get(), nullptr) < 0) {
      FISHMOCAP_THROW(file.string() << ": not a video that FFmpeg can open (no stream information)");
    }
    const AVCodec* decoder = nullptr;
    stream_index_ = av_find_best_stream(format_.get(), AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
    if (stream_index_ < 0 || decoder == nullptr) FISHMOCAP_THROW(file.string() << ": no video stream FFmpeg decodes");
    stream_ = format_->streams[stream_index_];
    codec_.reset(avcodec_alloc_context3(decoder));
    if (!codec_ || avcodec_parameters_to_context(codec_.get(), stream_->codecpar) < 0) {
      FISHMOCAP_THROW(file.string() << ": the video's codec parameters are unusable");
    }
    codec_->thread_count = 0;  // as many as the machine has cores
    codec_->thread_type = FF_THREAD_FRAME | FF_THREAD_SLICE;
    if (avcodec_open2(codec_.get(), decoder, nullptr) < 0) {
      FISHMOCAP_THROW(file.string() << ": FFmpeg cannot open a decoder for " << decoder->name);
    }
    packet_.reset(av_packet_alloc());
    decoded_.reset(av_frame_alloc());
    // The nominal rate (the stream's base rate, else its average).
    const AVRational rate = stream_->r_frame_rate.num > 0 ? stream_->r_frame_rate : stream_->avg_frame_rate;
    frames_per_second_ = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
    if (!(frames_per_second_ > 0)) FISHMOCAP_THROW(file.string() << ": the video has no frame rate");
    interval_msec_ = 1000.0 / frames_per_second_;
    announced_frames_ = static_cast<int>(stream_->nb_frames);
    if (announced_frames_ <= 0 && format_->duration > 0) {
      announced_frames_ = static_cast<int>(std::lround(format_->duration * frames_per_second_ / AV_TIME_BASE));
    }
    if (!GrabNext()) FISHMOCAP_THROW(file.string() << ": the first frame does not decode (unsupported codec?)");
    width_ = decoded_->width;
    height_ = decoded_->height;
    channels_ = 3;
  }

  std::vector<int> ReadSpread(int count, std::vector<Image8>* frames, std::vector<Image8>* luma) override {
    const int num_entries = avformat_index_get_entries_count(stream_);
    std::vector<int64_t> keyframes;  // their timestamps, in the stream's time base
    for (int i = 0; i < num_entries; ++i) {
      const AVIndexEntry* entry = avformat_index_get_entry(stream_, i);
      if (entry != nullptr && (entry->flags & AVINDEX_KEYFRAME) && !(entry->flags & AVINDEX_DISCARD_FRAME)) {
        keyframes.push_back(entry->timestamp);
      }
    }
    std::sort(keyframes.begin(), keyframes.end());
    keyframes.erase(std::unique(keyframes.begin(), keyframes.end()), keyframes.end());
    if (static_cast<int>(keyframes.size()) < kMinSpreadKeyframes) return ReadSpreadInOrder(count, frames, luma);
    std::vector<int> indices;
    codec_->skip_frame = AVDISCARD_NONKEY;
    for (const int k : SpreadIndices(std::max(1, count), static_cast<int>(keyframes.size()))) {
      if (av_seek_frame(format_.get(), stream_index_, keyframes[size_t(k)], AVSEEK_FLAG_BACKWARD) < 0) continue;
      avcodec_flush_buffers(codec_.get());
      draining_ = false;
      if (!DecodeNext() || !AppendDecoded(frames, luma)) continue;
      indices.push_back(static_cast<int>(std::lround(TimestampMsec() / interval_msec_)));
    }
    codec_->skip_frame = AVDISCARD_DEFAULT;
    ended_ = true;  // the source is spent: Read reports the end
    return indices;
  }

 private:
  // ReadSpread without enough keyframes: decodes in order, skipping the
  // frames that no other frame references (the decoder need not decode
  // them; with B-frames about half of H.264's), and keeps the first decoded
  // frame at or after each of `count` indices spread evenly.
  std::vector<int> ReadSpreadInOrder(int count, std::vector<Image8>* frames, std::vector<Image8>* luma) {
    codec_->skip_frame = AVDISCARD_NONREF;
    std::vector<int> indices;
    for (const int target : SpreadIndices(std::max(1, count), std::max(1, announced_frames_))) {
      while (!ended_ && grabbed_index_ < target) GrabNext();
      if (ended_) break;
      if ((!indices.empty() && grabbed_index_ <= indices.back()) || !AppendDecoded(frames, luma)) continue;
      indices.push_back(grabbed_index_);
    }
    codec_->skip_frame = AVDISCARD_DEFAULT;
    ended_ = true;  // the source is spent: Read reports the end
    return indices;
  }

  FrameInput DoRead(int index, Image8* frame, Image8* luma) override {
    FISHMOCAP_CHECK(index >= requested_) << description_ << ": frames must be read in increasing order";
    requested_ = index;
    while (!ended_ && grabbed_index_ < index) GrabNext();
    if (ended_ && grabbed_index_ < index) return FrameInput::kEnded;
    if (grabbed_index_ > index) return FrameInput::kDropped;
    return Convert(frame, luma) ? FrameInput::kOk : FrameInput::kUnreadable;
  }

  // Decodes the next frame of the stream into decoded_; false at the end. A
  // packet the decoder rejects (a damaged one) is skipped.
  bool DecodeNext() {
    for (;;) {
      const int received = avcodec_receive_frame(codec_.get(), decoded_.get());
      if (received == 0) return true;
      if (received != AVERROR(EAGAIN) || draining_) return false;
      if (av_read_frame(format_.get(), packet_.get()) < 0) {
        avcodec_send_packet(codec_.get(), nullptr);  // the end: drain the decoder's delayed frames
        draining_ = true;
        continue;
      }
      if (packet_->stream_index == stream_index_) avcodec_send_packet(codec_.get(), packet_.get());
      av_packet_unref(packet_.get());
    }
  }

  // The decoded frame's presentation time from the stream's start, ms.
  double TimestampMsec() const {
    int64_t timestamp = decoded_->best_effort_timestamp;
    if (timestamp == AV_NOPTS_VALUE) timestamp = decoded_->pts;
    if (timestamp == AV_NOPTS_VALUE) return last_msec_ + interval_msec_;
    const int64_t start = stream_->start_time == AV_NOPTS_VALUE ? 0 : stream_->start_time;
    return 1000.0 * av_q2d(stream_->time_base) * double(timestamp - start);
  }

  // Decodes the next frame (without converting it) and places it by its
  // timestamp: the previous frame's index plus the gap in frame intervals.
  // The interval is the container's nominal one, or the smallest gap seen
  // when that is shorter (containers with dropped frames may report their
  // average rate). Timestamps that do not advance (broken containers, the
  // decoder's last frames) count as the next frame.
  bool GrabNext() {
    if (!DecodeNext()) {
      ended_ = true;
      return false;
    }
    const double msec = TimestampMsec();
    if (grabbed_index_ < 0) {
      grabbed_index_ = 0;
    } else {
      const double gap = msec - last_msec_;
      if (gap > 0) interval_msec_ = std::min(interval_msec_, gap);
      grabbed_index_ += std::max(1, static_cast<int>(std::lround(gap / interval_msec_)));
    }
    if (msec > last_msec_ || grabbed_index_ == 0) last_msec_ = msec;
    return true;
  }

  // Appends the decoded frame to `frames` (and its luma to `luma` when not
  // null); false, appending nothing, when it does not convert.
  bool AppendDecoded(std::vector<Image8>* frames, std::vector<Image8>* luma) {
    Image8 frame, frame_luma;
    if (!Convert(&frame, luma != nullptr ? &frame_luma : nullptr)) return false;
    frames->push_back(std::move(frame));
    if (luma != nullptr) luma->push_back(std::move(frame_luma));
    return true;
  }

  // The decoded frame in channels_ into `frame`, and its luma into `luma`
  // when not null; false when it has another size than the first frame.
  bool Convert(Image8* frame, Image8* luma) {
    if (decoded_->width != width_ || decoded_->height != height_) return false;
    const auto format = static_cast<AVPixelFormat>(decoded_->format);
    if (luma != nullptr) ConvertTo(format, 1, luma);
    ConvertTo(format, channels_, frame);
    return true;
  }

  void ConvertTo(AVPixelFormat format, int channels, Image8* out) {
    const cv::Mat pixels = Fit(width_, height_, channels, out);
    if (channels == 1 && HasLumaPlane(format)) {
      cv::Mat(height_, width_, CV_8UC1, decoded_->data[0], size_t(decoded_->linesize[0])).copyTo(pixels);
      return;
    }
    std::unique_ptr<SwsContext, ScalerFreer>& cached = channels == 1 ? to_gray_ : to_rgb_;
    cached.reset(sws_getCachedContext(cached.release(), width_, height_, format, width_, height_,
                                      channels == 1 ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_RGB24, SWS_BILINEAR, nullptr,
                                      nullptr, nullptr));
    SwsContext* scaler = cached.get();
    FISHMOCAP_CHECK(scaler != nullptr) << description_ << ": no conversion from pixel format "
                                       << av_get_pix_fmt_name(format);
    AVPixelFormat& configured = configured_format_[channels == 1 ? 0 : 1];
    if (configured != format) {
      configured = format;
      // The matrix the video declares (BT.601 when it declares none) and its
      // range, set when the context is made for a pixel format.
      const int colour_space = decoded_->colorspace == AVCOL_SPC_UNSPECIFIED ? SWS_CS_DEFAULT : decoded_->colorspace;
      sws_setColorspaceDetails(scaler, sws_getCoefficients(colour_space), decoded_->color_range == AVCOL_RANGE_JPEG,
                               sws_getCoefficients(SWS_CS_DEFAULT), 1, 0, 1 << 16, 1 << 16);
    }
    // swscale's vector code may write past the end of a row whose width is
    // no multiple of 32 pixels: such frames go through a padded buffer.
    const int row_bytes = width_ * channels;
    if (width_ % 32 == 0) {
      uint8_t* planes[1] = {out->data.data()};
      const int strides[1] = {row_bytes};
      sws_scale(scaler, decoded_->data, decoded_->linesize, 0, height_, planes, strides);
      return;
    }
    const int stride = (row_bytes + 63) / 64 * 64;
    padded_.resize(size_t(stride) * size_t(height_ + 1));
    uint8_t* planes[1] = {padded_.data()};
    const int strides[1] = {stride};
    sws_scale(scaler, decoded_->data, decoded_->linesize, 0, height_, planes, strides);
    cv::Mat(height_, width_, CV_8UC(channels), padded_.data(), size_t(stride)).copyTo(pixels);
  }

  std::filesystem::path file_;
  std::unique_ptr<AVFormatContext, FormatCloser> format_;
  std::unique_ptr<AVCodecContext, CodecFreer> codec_;
  std::unique_ptr<AVPacket, PacketFreer> packet_;
  std::unique_ptr<AVFrame, FrameFreer> decoded_;  // the frame decoded last
  std::unique_ptr<SwsContext, ScalerFreer> to_rgb_, to_gray_;  // conversions, made when first needed
  AVPixelFormat configured_format_[2] = {AV_PIX_FMT_NONE, AV_PIX_FMT_NONE};  // of to_gray_, to_rgb_
  std::vector<uint8_t> padded_;  // a conversion's rows, padded (ConvertTo)
  AVStream* stream_ = nullptr;  // owned by format_
  int stream_index_ = -1;
  bool draining_ = false;   // the demuxer has ended; the decoder gives its delayed frames
  int grabbed_index_ = -1;  // index of the frame grabbed last
  int requested_ = 0;
  bool ended_ = false;
  double last_msec_ = 0.0;      // timestamp of the last frame that advanced it
  double interval_msec_ = 0.0;  // frame interval
};

// Gray stays gray and colour is BGR (alpha dropped), 8 or 16 bit, turned as
// the file's EXIF orientation says.
constexpr int kReadFlags = cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR;

class ImageFolderSource : public FrameSource {
 public:
  explicit ImageFolderSource(const std::filesystem::path& folder) {
    description_ = "images " + folder.string();
    files_ = ListImageFiles(folder);
    announced_frames_ = static_cast<int>(files_.size());
    const cv::Mat first = cv::imread(files_.front().string(), kReadFlags);
    if (first.empty()) FISHMOCAP_THROW(files_.front().string() << ": not a readable image");
    width_ = first.cols;
    height_ = first.rows;
    channels_ = first.channels() == 1 ? 1 : 3;
    if (first.depth() == CV_16U) {
      double maximum = 0.0;
      cv::minMaxLoc(first.reshape(1), nullptr, &maximum);
      int bits = 8;
      while (bits < 16 && maximum >= (1 << bits)) ++bits;
      scale_16_bit_ = 255.0 / ((1 << bits) - 1);
    }
  }

 private:
  FrameInput DoRead(int index, Image8* frame, Image8* luma) override {
    if (index < 0 || index >= static_cast<int>(files_.size())) return FrameInput::kEnded;
    cv::Mat loaded = cv::imread(files_[index].string(), kReadFlags);
    if (loaded.empty() || loaded.cols != width_ || loaded.rows != height_) return FrameInput::kUnreadable;
    if (loaded.depth() == CV_16U) loaded.convertTo(loaded, CV_8U, scale_16_bit_);
    if (loaded.depth() != CV_8U) return FrameInput::kUnreadable;
    if (luma != nullptr) ConvertTo(loaded, 1, luma);
    ConvertTo(loaded, channels_, frame);
    return FrameInput::kOk;
  }

  void ConvertTo(const cv::Mat& loaded, int channels, Image8* out) const {
    const cv::Mat pixels = Fit(width_, height_, channels, out);
    if (loaded.channels() == 1 && channels == 1) {
      loaded.copyTo(pixels);
    } else {
      cv::cvtColor(loaded, pixels,
                   loaded.channels() == 1 ? cv::COLOR_GRAY2RGB : channels == 1 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGR2RGB);
    }
  }

  std::vector<std::filesystem::path> files_;
  double scale_16_bit_ = 255.0 / 65535.0;
};

}  // namespace

std::vector<std::filesystem::path> ListImageFiles(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) FISHMOCAP_THROW(folder.string() << ": no such folder");
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    std::string extension = entry.path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
    if (entry.is_regular_file() && (extension == ".png" || extension == ".pgm" || extension == ".tif" ||
                                    extension == ".tiff" || extension == ".jpg" || extension == ".jpeg" ||
                                    extension == ".bmp")) {
      files.push_back(entry.path());
    }
  }
  if (files.empty()) FISHMOCAP_THROW(folder.string() << ": no PNG, TIFF, JPEG, PGM or BMP images in the folder");
  std::sort(files.begin(), files.end());
  return files;
}

void FrameSource::set_channels(int channels) {
  FISHMOCAP_CHECK(channels == 1 || channels == 3) << description_ << ": frames have 1 or 3 channels, not " << channels;
  channels_ = channels;
}

std::vector<int> FrameSource::ReadSpread(int count, std::vector<Image8>* frames, std::vector<Image8>* luma) {
  std::vector<int> indices;
  for (const int index : SpreadIndices(std::max(1, count), std::max(1, announced_frames_))) {
    Image8 frame, frame_luma;
    if (Read(index, &frame, luma != nullptr ? &frame_luma : nullptr) != FrameInput::kOk) continue;
    frames->push_back(std::move(frame));
    if (luma != nullptr) luma->push_back(std::move(frame_luma));
    indices.push_back(index);
  }
  return indices;
}

const char* FrameInputName(FrameInput input) {
  switch (input) {
    case FrameInput::kOk: return "ok";
    case FrameInput::kDropped: return "dropped";
    case FrameInput::kUnreadable: return "unreadable";
    case FrameInput::kEnded: return "ended";
  }
  return "?";
}

std::unique_ptr<FrameSource> FrameSource::OpenVideo(const std::filesystem::path& file) {
  return std::make_unique<VideoFrameSource>(file);
}

std::unique_ptr<FrameSource> FrameSource::OpenImages(const std::filesystem::path& folder) {
  return std::make_unique<ImageFolderSource>(folder);
}

}  // namespace fishmocap
