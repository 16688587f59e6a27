#pragma once
// Where frames come from (ARCHITECTURE.md, "Seams for tests"): a V4L2 camera through OpenCV, a
// video file, the renderer, or none. One interface, one coverage-map pipeline behind it. Each
// source is thread-bound: one thread calls read(); the V4L2 source has a capture thread of its
// own inside.

#include <chrono>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "camera/renderer.hpp"
#include "config/config.hpp"

namespace coverd::camera {

enum class ReadStatus {
  frame,        // `out` holds the next frame
  end,          // the stream is over (end of a file, the none source)
  unavailable,  // no frame now (device missing, unplugged, silent); the source retries itself
};

struct ReadResult {
  ReadStatus status = ReadStatus::frame;
  std::string message;  // for unavailable (and a failed open): what is wrong, naming the device
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame: CV_8UC3 BGR, or CV_8UC1 luma (a YUYV camera's, yuyv_luma). Blocks at most the
  // source's read timeout.
  virtual ReadResult read(cv::Mat& out) = 0;
  // The next frame in colour (CV_8UC3 BGR), for a reference image, whose red pixels are the
  // obstacles: a source that delivers luma to save work converts or decodes this one in full.
  // Only a source with no colour at all (a greyscale camera) gives CV_8UC1 here.
  virtual ReadResult read_colour(cv::Mat& out) { return read(out); }
  // "v4l2:/dev/video0", "file:run.mkv", "sim", "none".
  virtual std::string describe() const = 0;
};

// Always at its end.
class NoneSource final : public FrameSource {
 public:
  ReadResult read(cv::Mat&) override { return {ReadStatus::end, {}}; }
  std::string describe() const override { return "none"; }
};

// A video file, any format OpenCV's FFmpeg back end reads. With `luma`, a Motion-JPEG file is
// read as its JPEG images' Y component alone (CV_8UC1): JFIF's Y is eq. (1)'s weighted sum, and
// decoding only it skips the chroma and the colour conversion, about half the cost of a frame;
// other formats come as BGR either way. Throws std::runtime_error naming the file when it cannot
// be opened.
class FileSource final : public FrameSource {
 public:
  explicit FileSource(const std::string& path, bool luma = false);
  ~FileSource() override;
  ReadResult read(cv::Mat& out) override;
  ReadResult read_colour(cv::Mat& out) override;
  std::string describe() const override { return "file:" + path_; }
  double fps() const;
  std::int64_t frame_count() const;  // as the container says; may be 0 when unknown
  std::int64_t frames_read() const;  // frames read() and read_colour() have returned

 private:
  ReadResult next(cv::Mat& out, bool colour);
  struct Impl;
  std::string path_;
  std::unique_ptr<Impl> impl_;
};

// Frames from the renderer; the robot's position for each comes from `next_position` (world
// metres), whose nullopt ends the stream.
class RenderedSource final : public FrameSource {
 public:
  using Positions = std::function<std::optional<Eigen::Vector2d>()>;
  RenderedSource(const config::World& world, const RenderSettings& settings,
                 Positions next_position);
  ReadResult read(cv::Mat& out) override;
  std::string describe() const override { return "sim"; }
  Renderer& renderer() { return renderer_; }

 private:
  Renderer renderer_;
  Positions next_;
};

struct V4l2Settings {
  std::string device = "/dev/video0";
  int width = 640;                    // camera.width
  int height = 480;                   // camera.height
  double fps = 25;                    // camera.fps
  std::string pixel_format = "YUYV";  // camera.pixel_format: YUYV (luma, yuyv_luma) or MJPG
  int read_timeout_ms = 2000;         // camera.read_timeout_ms
  int retry_ms = 1000;                // camera.retry_ms: wait before reopening a lost device
};

// A YUYV frame's (CV_8UC2) luma, CV_8UC1: eq. (1) of its colour (cv::COLOR_YUV2BGR_YUYV), the
// luma of a reference read from the same camera in colour to the level. The raw Y plane is not:
// it is in video range (16..235), up to 20 levels off, and more where the colour clips.
void yuyv_luma(const cv::Mat& yuyv, cv::Mat& out);

// A V4L2 camera (cv::CAP_V4L2). A capture thread opens the device, reads frames into a one-slot
// mailbox and, when the device fails or goes away, closes it and reopens it every retry_ms.
// read() waits up to read_timeout_ms for a frame newer than the last one it returned, so an
// unplugged or stalled camera is reported ("unavailable", with the reason) instead of hanging the
// caller. The camera must give camera.pixel_format at camera.width x camera.height. YUYV frames
// are delivered as their luma (yuyv_luma, CV_8UC1), or converted to BGR by read_colour(); MJPG
// ones as BGR.
// OpenCV's V4L2 back end waits up to OPENCV_VIDEOIO_V4L_SELECT_TIMEOUT seconds (10 unless set)
// inside one read for a frame, so a stalled camera holds the capture thread, its reopening and
// the daemon's exit that long. This sets it to `read_timeout_ms` rounded up to whole seconds
// (1 to 10), unless the environment already does. It calls setenv(): call it before other threads
// run. OpenCV reads the variable once, at the first wait.
void bound_v4l2_frame_wait(int read_timeout_ms);

class V4l2Source final : public FrameSource {
 public:
  explicit V4l2Source(const V4l2Settings& settings);
  // Stops the capture thread; it may wait for one blocked device read (bound_v4l2_frame_wait).
  ~V4l2Source() override;
  ReadResult read(cv::Mat& out) override;
  ReadResult read_colour(cv::Mat& out) override;
  std::string describe() const override { return "v4l2:" + settings_.device; }

 private:
  struct Impl;
  V4l2Settings settings_;
  std::unique_ptr<Impl> impl_;
};

// The source camera.source names ("none", "file:PATH", "v4l2:DEVICE"; "sim" needs positions and
// is built by its owner with RenderedSource). Throws std::runtime_error when a file cannot be
// opened or the source is "sim".
std::unique_ptr<FrameSource> open_source(const config::CameraConfig& camera);

}  // namespace coverd::camera
