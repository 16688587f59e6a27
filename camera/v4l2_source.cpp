#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "camera/frame_source.hpp"
#include "config/files.hpp"

namespace coverd::camera {

namespace {

int fourcc(const std::string& code) {
  return cv::VideoWriter::fourcc(code[0], code[1], code[2], code[3]);
}

// Why a device OpenCV would not open as a camera is not one, in the words an operator acts on:
// not there (unplugged), not a device, no permission (the video group), in use (by whom), or
// a device that is no V4L2 capture device.
std::string why_not_a_camera(const std::string& device) {
  struct stat st {};
  if (::stat(device.c_str(), &st) != 0)
    return "there is no " + device +
           (errno == ENOENT ? " (unplugged?)" : ": " + std::string(std::strerror(errno)));
  if (!S_ISCHR(st.st_mode)) return device + " is not a device";
  const int fd = ::open(device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == EACCES || err == EPERM)
      return "permission denied on " + device + " (the daemon's user must be in its group, video)";
    if (err == EBUSY) {
      const std::string holders = files::describe_openers(device);
      return device + " is busy" + (holders.empty() ? std::string() : ": in use by " + holders);
    }
    return "cannot open " + device + ": " + std::strerror(err);
  }
  v4l2_capability cap{};
  const bool v4l2 = ::ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0;
  ::close(fd);
  if (!v4l2) return device + " is no V4L2 device";
  const std::uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0)
    return device +
           " is a V4L2 device that captures no video (a camera's metadata node? try "
           "the one beside it)";
  // A camera streams to one program at a time.
  const std::string holders = files::describe_openers(device);
  return device + " would not stream" +
         (holders.empty() ? std::string() : ": it is also open in " + holders);
}

std::string fourcc_text(int code) {
  std::string text;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((code >> (8 * i)) & 0xff);
    text += c >= 32 && c < 127 ? c : '?';
  }
  return text;
}

}  // namespace

// The capture thread owns the cv::VideoCapture; read() and the thread meet at the mailbox.
struct V4l2Source::Impl {
  explicit Impl(const V4l2Settings& s) : settings(s), thread([this] { run(); }) {}
  ~Impl() {
    {
      std::lock_guard lock(mutex);
      stopping = true;
    }
    wake.notify_all();
    thread.join();
  }

  // Capture thread: (re)open, read, post; on failure note why, close, wait retry_ms.
  void run() {
    cv::VideoCapture capture;
    cv::Mat raw;
    while (!stop_requested()) {
      if (!capture.isOpened()) {
        std::string why = open(capture);
        if (!why.empty()) {
          fail(why);
          wait_retry();
          continue;
        }
      }
      bool ok = false;
      std::string why = "the camera stopped delivering frames (unplugged?)";
      try {
        ok = capture.read(raw) && !raw.empty();
      } catch (const cv::Exception& e) {
        why = e.err;
      }
      // YUYV without conversion comes as CV_8UC2 (posted as it is: the reader takes its luma,
      // or converts it to colour for a reference), MJPG decoded to BGR. Anything else (a raw
      // buffer OpenCV hands over after falling back to another format) is refused.
      const int expected = settings.pixel_format == "YUYV" ? CV_8UC2 : CV_8UC3;
      if (ok &&
          (raw.type() != expected || raw.cols != settings.width || raw.rows != settings.height)) {
        ok = false;
        why = "a frame of " + std::to_string(raw.cols) + " x " + std::to_string(raw.rows) +
              ", OpenCV type " + std::to_string(raw.type()) + ", not " +
              std::to_string(settings.width) + " x " + std::to_string(settings.height) + " in " +
              settings.pixel_format;
      }
      if (!ok) {
        fail(describe() + ": " + why + "; reopening");
        capture.release();
        wait_retry();
        continue;
      }
      post(raw);
    }
  }

  std::string open(cv::VideoCapture& capture) {
    const auto& s = settings;
    try {
      if (!capture.open(s.device, cv::CAP_V4L2))
        return "cannot open " + s.device + " as a V4L2 camera: " + why_not_a_camera(s.device);
      capture.set(cv::CAP_PROP_FOURCC, fourcc(s.pixel_format));
      capture.set(cv::CAP_PROP_FRAME_WIDTH, s.width);
      capture.set(cv::CAP_PROP_FRAME_HEIGHT, s.height);
      capture.set(cv::CAP_PROP_FPS, s.fps);
      // OpenCV falls back to another format, silently, when the camera refuses this one.
      const int got = static_cast<int>(capture.get(cv::CAP_PROP_FOURCC));
      // Some cameras' Motion-JPEG is V4L2's "JPEG": the same frames to OpenCV.
      const bool same =
          got == fourcc(s.pixel_format) || (s.pixel_format == "MJPG" && got == fourcc("JPEG"));
      if (!same) {
        capture.release();
        return s.device + ": the camera gives " + fourcc_text(got) + ", not the configured " +
               s.pixel_format + " (camera.pixel_format)";
      }
      // Raw YUYV, converted by the reader (yuyv_luma, or to colour for a reference).
      if (s.pixel_format == "YUYV") capture.set(cv::CAP_PROP_CONVERT_RGB, 0);
      const int w = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_WIDTH));
      const int h = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_HEIGHT));
      if (w != s.width || h != s.height) {
        capture.release();
        return s.device + ": the camera gives " + std::to_string(w) + " x " + std::to_string(h) +
               ", not the configured " + std::to_string(s.width) + " x " + std::to_string(s.height);
      }
    } catch (const cv::Exception& e) {
      capture.release();
      return "cannot open " + s.device + ": " + e.err;
    }
    return {};
  }

  std::string describe() const { return settings.device; }

  bool stop_requested() {
    std::lock_guard lock(mutex);
    return stopping;
  }

  void wait_retry() {
    std::unique_lock lock(mutex);
    wake.wait_for(lock, std::chrono::milliseconds(settings.retry_ms), [this] { return stopping; });
  }

  void fail(const std::string& why) {
    std::lock_guard lock(mutex);
    error = why;
    ++failures;
    wake.notify_all();
  }

  void post(const cv::Mat& frame) {
    std::lock_guard lock(mutex);
    frame.copyTo(mailbox);
    ++sequence;
    error.clear();
    wake.notify_all();
  }

  // Caller's side: a frame newer than the last taken, or why there is none. Waits for a new
  // frame or a new failure, so a caller retrying on a missing device is paced by retry_ms.
  // A YUYV frame is handed over as its luma (yuyv_luma), or in colour; converted
  // after the mailbox is let go, so the capture thread never waits on it.
  ReadResult take(cv::Mat& out, bool colour) {
    std::unique_lock lock(mutex);
    const std::uint64_t seen_failures = failures;
    wake.wait_for(lock, std::chrono::milliseconds(settings.read_timeout_ms),
                  [&] { return sequence != taken || failures != seen_failures; });
    if (sequence != taken) {
      cv::Mat frame;
      std::swap(frame, mailbox);  // the next post() fills a fresh one
      taken = sequence;
      lock.unlock();
      if (frame.type() != CV_8UC2)
        out = frame;
      else if (colour)
        cv::cvtColor(frame, out, cv::COLOR_YUV2BGR_YUYV);
      else
        yuyv_luma(frame, out);
      return {};
    }
    if (!error.empty()) return {ReadStatus::unavailable, error};
    return {ReadStatus::unavailable,
            settings.device + ": no frame for " + std::to_string(settings.read_timeout_ms) + " ms"};
  }

  V4l2Settings settings;
  std::mutex mutex;
  std::condition_variable wake;
  bool stopping = false;
  cv::Mat mailbox;
  std::uint64_t sequence = 0;  // frames posted
  std::uint64_t taken = 0;     // the last one read() returned
  std::uint64_t failures = 0;
  std::string error;   // the current failure; cleared by the next frame
  std::thread thread;  // last: starts once the rest is built
};

V4l2Source::V4l2Source(const V4l2Settings& settings)
    : settings_(settings), impl_(std::make_unique<Impl>(settings)) {}

V4l2Source::~V4l2Source() = default;

ReadResult V4l2Source::read(cv::Mat& out) {
  return impl_->take(out, false);
}

ReadResult V4l2Source::read_colour(cv::Mat& out) {
  return impl_->take(out, true);
}

void bound_v4l2_frame_wait(int read_timeout_ms) {
  // Never longer than OpenCV's own 10 s: the daemon's exit waits for one such read.
  const int seconds = std::clamp((read_timeout_ms + 999) / 1000, 1, 10);
  ::setenv("OPENCV_VIDEOIO_V4L_SELECT_TIMEOUT", std::to_string(seconds).c_str(), 0);
}

}  // namespace coverd::camera
