#include "camera/frame_source.hpp"

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

namespace coverd::camera {

void yuyv_luma(const cv::Mat& yuyv, cv::Mat& out) {
  // Through colour, as a reference is: the one way that agrees where the colour clips (a vivid
  // red block's edge). Two conversions of a 640 x 480 frame, about a millisecond.
  cv::Mat bgr;
  cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
  cv::cvtColor(bgr, out, cv::COLOR_BGR2GRAY);
}

struct FileSource::Impl {
  cv::VideoCapture capture;
  bool jpeg_luma = false;  // packets are JPEG images, decoded to their Y component
  cv::Mat pending;         // a frame read ahead while probing (its packet is still `packet`)
  cv::Mat packet;
  std::int64_t frames = 0;  // frames returned so far

  // imdecode leaves its destination as it was when the data does not decode: a fresh one each
  // time, or a broken frame would pass for the one before it.
  bool decode(int flags, cv::Mat& out) const {
    cv::Mat decoded;
    cv::imdecode(packet, flags, &decoded);
    if (decoded.empty()) return false;
    out = decoded;
    return true;
  }

  // Motion JPEG in raw mode: the demuxer's packets, each one JPEG image. Keeps raw mode only
  // when the first packet decodes.
  void try_jpeg_luma() {
    const int mjpg = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    if (static_cast<int>(capture.get(cv::CAP_PROP_FOURCC)) != mjpg) return;
    if (!capture.set(cv::CAP_PROP_FORMAT, -1)) return;
    if (capture.read(packet) && !packet.empty() && packet.rows == 1 &&
        decode(cv::IMREAD_GRAYSCALE, pending)) {
      jpeg_luma = true;
      return;
    }
    pending.release();
    capture.set(cv::CAP_PROP_FORMAT, CV_8UC3);
    capture.set(cv::CAP_PROP_POS_FRAMES, 0);
  }
};

FileSource::FileSource(const std::string& path, bool luma)
    : path_(path), impl_(std::make_unique<Impl>()) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw std::runtime_error(path + ": cannot read the video: no such file");
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error(path + ": cannot read the video: a directory");
  bool opened = false;
  try {
    opened = impl_->capture.open(path, cv::CAP_FFMPEG);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot read the video: " + e.err);
  }
  if (!opened)
    throw std::runtime_error(path + ": cannot read the video (not a format FFmpeg decodes?)");
  if (luma) {
    try {
      impl_->try_jpeg_luma();
    } catch (const cv::Exception&) {
      impl_->capture.open(path, cv::CAP_FFMPEG);  // back to plain decoding from the start
    }
  }
}

FileSource::~FileSource() = default;

ReadResult FileSource::read(cv::Mat& out) {
  return next(out, false);
}

ReadResult FileSource::read_colour(cv::Mat& out) {
  return next(out, true);
}

ReadResult FileSource::next(cv::Mat& out, bool colour) {
  Impl& d = *impl_;
  const auto broken = [&] {
    return ReadResult{ReadStatus::end,
                      path_ + ": frame " + std::to_string(d.frames + 1) + " does not decode"};
  };
  try {
    if (d.jpeg_luma) {
      if (!d.pending.empty()) {  // the probe's frame: its packet is still at hand
        if (colour && !d.decode(cv::IMREAD_COLOR, d.pending)) return broken();
        out = d.pending;
        d.pending = cv::Mat();
      } else {
        if (!d.capture.read(d.packet) || d.packet.empty()) return {ReadStatus::end, {}};
        if (!d.decode(colour ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE, out)) return broken();
      }
    } else if (!d.capture.read(out) || out.empty()) {
      return {ReadStatus::end, {}};
    }
  } catch (const cv::Exception& e) {
    return {ReadStatus::end, path_ + ": " + e.err};
  }
  ++d.frames;
  return {};
}

std::int64_t FileSource::frames_read() const {
  return impl_->frames;
}

double FileSource::fps() const {
  return impl_->capture.get(cv::CAP_PROP_FPS);
}

std::int64_t FileSource::frame_count() const {
  return static_cast<std::int64_t>(impl_->capture.get(cv::CAP_PROP_FRAME_COUNT));
}

RenderedSource::RenderedSource(const config::World& world, const RenderSettings& settings,
                               Positions next_position)
    : renderer_(world, settings), next_(std::move(next_position)) {}

ReadResult RenderedSource::read(cv::Mat& out) {
  const auto p = next_ ? next_() : std::nullopt;
  if (!p) return {ReadStatus::end, {}};
  renderer_.frame(p->x(), p->y(), out);
  return {};
}

std::unique_ptr<FrameSource> open_source(const config::CameraConfig& camera) {
  const std::string& s = camera.source;
  if (s == "none") return std::make_unique<NoneSource>();
  if (s.rfind("file:", 0) == 0) return std::make_unique<FileSource>(s.substr(5));
  if (s.rfind("v4l2:", 0) == 0) {
    V4l2Settings v;
    v.device = s.substr(5);
    v.width = camera.width;
    v.height = camera.height;
    v.fps = camera.fps;
    v.pixel_format = camera.pixel_format;
    v.read_timeout_ms = camera.read_timeout_ms;
    v.retry_ms = camera.retry_ms;
    return std::make_unique<V4l2Source>(v);
  }
  throw std::runtime_error("camera.source \"" + s +
                           "\": the rendered camera is built by its owner, from the emulator");
}

}  // namespace coverd::camera
