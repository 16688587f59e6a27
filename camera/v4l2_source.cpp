#include <condition_variable>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "camera/frame_source.hpp"

namespace coverd::camera {

namespace {

int fourcc(const std::string& code) {
  return cv::VideoWriter::fourcc(code[0], code[1], code[2], code[3]);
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
      // YUYV without conversion comes as CV_8UC2 (posted as it is: the reader takes its Y plane,
      // or converts it to colour for a reference), others as BGR or grey.
      if (ok && raw.type() != CV_8UC2 && raw.type() != CV_8UC3 && raw.type() != CV_8UC1) {
        ok = false;
        why = "frames of an unexpected type (OpenCV type " + std::to_string(raw.type()) + ")";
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
        return "cannot open " + s.device + " as a V4L2 camera (missing, not a camera, or busy)";
      capture.set(cv::CAP_PROP_FOURCC, fourcc(s.pixel_format));
      capture.set(cv::CAP_PROP_FRAME_WIDTH, s.width);
      capture.set(cv::CAP_PROP_FRAME_HEIGHT, s.height);
      capture.set(cv::CAP_PROP_FPS, s.fps);
      // Raw YUYV: the Y plane is the luma the pipeline wants; no colour conversion.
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
  // A YUYV frame is handed over as its Y plane, eq. (1)'s luma already, or in colour.
  ReadResult take(cv::Mat& out, bool colour) {
    std::unique_lock lock(mutex);
    const std::uint64_t seen_failures = failures;
    wake.wait_for(lock, std::chrono::milliseconds(settings.read_timeout_ms),
                  [&] { return sequence != taken || failures != seen_failures; });
    if (sequence != taken) {
      if (mailbox.type() != CV_8UC2)
        mailbox.copyTo(out);
      else if (colour)
        cv::cvtColor(mailbox, out, cv::COLOR_YUV2BGR_YUYV);
      else
        cv::extractChannel(mailbox, out, 0);
      taken = sequence;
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

}  // namespace coverd::camera
