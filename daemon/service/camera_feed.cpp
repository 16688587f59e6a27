#include "daemon/service/camera_feed.hpp"

#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <boost/asio/post.hpp>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "camera/coverage_map.hpp"
#include "camera/frame_source.hpp"
#include "camera/map_image.hpp"
#include "camera/renderer.hpp"
#include "camera/setup.hpp"
#include "config/error.hpp"
#include "daemon/service/records.hpp"

namespace coverd::daemon {
namespace {

using Clock = std::chrono::steady_clock;

std::error_code unavailable() {
  return std::make_error_code(std::errc::no_such_device);
}

// The rendered camera has a built-in view; a real one needs camera.corners (this throws without).
camera::MapSettings settings_for(const CameraFeedOptions& o, bool sim) {
  const auto& cam = o.config.camera;
  return camera::map_settings(
      o.config, sim ? std::optional(camera::default_corners(cam.width, cam.height)) : std::nullopt);
}

// CoverageMap wants a BGR reference; a greyscale camera's frame becomes grey BGR (no obstacles).
cv::Mat as_bgr(const cv::Mat& frame) {
  if (frame.type() == CV_8UC3) return frame.clone();
  cv::Mat bgr;
  cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

}  // namespace

std::optional<CameraFeed::FileStamp> CameraFeed::stamp_of(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::nullopt;
  return CameraFeed::FileStamp{
      static_cast<std::uintmax_t>(st.st_dev), static_cast<std::uintmax_t>(st.st_ino),
      static_cast<std::uintmax_t>(st.st_size),
      static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec};
}

CameraFeed::CameraFeed(asio::any_io_executor ex, CameraFeedOptions options)
    : ex_(std::move(ex)), options_(std::move(options)) {
  const auto& cam = options_.config.camera;
  sim_ = cam.source == "sim";
  file_ = cam.source.rfind("file:", 0) == 0;
  const bool v4l2 = cam.source.rfind("v4l2:", 0) == 0;
  const auto settings = settings_for(options_, sim_);
  // The settings are checked now, naming the key, not at the first run: against the frame
  // size where it is known (the rendered camera and a V4L2 one deliver camera.width x
  // camera.height; a video file that is there has its own), else all but the corners' place.
  cv::Size frame;
  if (sim_ || v4l2) frame = {cam.width, cam.height};
  if (file_) frame = camera::video_frame_size(cam.source.substr(5));
  camera::check_map_settings(settings, frame, options_.config);
  if (!cam.reference.empty()) {
    try {
      file_reference_ = camera::load_reference(cam.reference);
    } catch (const config::InputError& e) {
      throw config::InputError(options_.config.source.string(), "camera.reference", e.what());
    }
    camera::check_map_settings(settings, file_reference_.size(), options_.config);
    // A camera delivers camera.width x camera.height (V4l2Source refuses anything else), as the
    // renderer does, and a video its own size: a reference of another size could map none of
    // their frames.
    const cv::Size size = file_reference_.size();
    if (!frame.empty() && size != frame)
      throw config::InputError(
          options_.config.source.string(), "camera.reference",
          cam.reference + " is " + std::to_string(size.width) + " x " +
              std::to_string(size.height) + ", not " +
              (file_ ? "the video's " : "the camera's camera.width x camera.height, ") +
              std::to_string(frame.width) + " x " + std::to_string(frame.height));
  }
}

CameraFeed::~CameraFeed() {
  stop();
}

void CameraFeed::set_true_position(TruePositionFn fn) {
  true_position_ = std::move(fn);
}

void CameraFeed::start(FeedEvents events) {
  if (thread_.joinable()) return;
  events_ = std::move(events);
  *alive_ = true;
  quit_ = false;
  thread_ = std::thread([this] { thread_main(); });
}

void CameraFeed::stop() {
  if (!thread_.joinable()) return;
  *alive_ = false;  // on the io thread: posted results still queued are dropped
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void CameraFeed::push(Command c) {
  {
    std::lock_guard lock(mutex_);
    commands_.push_back(std::move(c));
  }
  cv_.notify_all();
}

void CameraFeed::begin_run(Done done) {
  push({Op::begin_run, std::move(done), nullptr, {}, 0, nullptr});
}

void CameraFeed::end_run(std::string map_path, EndDone done) {
  push({Op::end_run, nullptr, nullptr, std::move(map_path), 0, std::move(done)});
}

void CameraFeed::capture_reference(Done done) {
  push({Op::reference, std::move(done), nullptr, {}, 0, nullptr});
}

void CameraFeed::map_png(std::size_t max_bytes, PngDone done) {
  push({Op::png, nullptr, std::move(done), {}, max_bytes, nullptr});
}

std::optional<CoverageAreas> CameraFeed::written_areas(const std::string& map_path) const {
  std::lock_guard lock(areas_mutex_);
  if (!last_written_ || last_written_->first != map_path) return std::nullopt;
  return last_written_->second;
}

bool CameraFeed::behind() const {
  const double mapped = mapped_until_s_.load();
  if (mapped < 0.0 || !true_position_) return false;
  const auto p = true_position_();
  return p && p->t_s - mapped > 2.0 / options_.sim_fps;
}

void CameraFeed::post(std::function<void()> f) {
  asio::post(ex_, [alive = alive_, f = std::move(f)] {
    if (*alive) f();
  });
}

void CameraFeed::set_link(bool up, const std::string& message) {
  if (link_reported_ && up == thread_link_up_ && (up || message == last_link_message_)) return;
  link_reported_ = true;
  thread_link_up_ = up;
  last_link_message_ = message;
  post([this, up, message] {
    link_up_ = up;
    if (events_.on_link) events_.on_link(up, message);
  });
}

std::string CameraFeed::describe_source() const {
  if (sim_) return "rendered camera (sim) of " + options_.world.name;
  return source_ ? source_->describe() : options_.config.camera.source;
}

std::string CameraFeed::too_changed_message() const {
  return fmt::format(
      "{}: frames differ from the reference over more than {:g} % of the map "
      "(camera.max_change_percent), which no robot does: a light switched on or off, the "
      "exposure changing, the camera moved or something else in view. They are left out of the "
      "map until one fits again (or capture a new reference with the tray empty)",
      describe_source(), options_.config.camera.max_change_percent);
}

CoverageAreas CameraFeed::map_areas() const {
  const camera::MapAreas a = map_->areas();
  return {static_cast<double>(a.total_px), static_cast<double>(a.obstacle_px),
          static_cast<double>(a.covered_px), map_->frames()};
}

void CameraFeed::post_areas() {
  const CoverageAreas areas = map_areas();
  {
    std::lock_guard lock(areas_mutex_);
    latest_areas_ = areas;
  }
  if (areas_pending_.exchange(true)) return;
  post([this] {
    areas_pending_ = false;
    CoverageAreas latest;
    {
      std::lock_guard lock(areas_mutex_);
      latest = latest_areas_;
    }
    if (events_.on_areas) events_.on_areas(latest);
  });
}

bool CameraFeed::ensure_source() {
  if (sim_) {
    if (!renderer_) {
      try {
        camera::RenderSettings rs;
        const auto& cam = options_.config.camera;
        rs.frame_w = cam.width;
        rs.frame_h = cam.height;
        rs.corners = settings_for(options_, true).corners;
        rs.robot_diameter_m = options_.config.robot.diameter_m;
        renderer_ = std::make_unique<camera::Renderer>(options_.world, rs);
      } catch (const std::exception& e) {
        set_link(false, std::string("the rendered camera: ") + e.what());
        return false;
      }
    }
    if (!true_position_) {
      set_link(false,
               "camera.source \"sim\" renders the built-in emulator's robot, and there is "
               "none (serial.device is not \"emulator\")");
      return false;
    }
    // Not while its frames cannot be mapped: the link would flap at the frame rate.
    if (unmappable_.empty()) set_link(true, describe_source());
    return true;
  }
  if (source_) return true;
  if (Clock::now() < next_open_) return false;
  next_open_ = Clock::now() + std::chrono::milliseconds(options_.config.camera.retry_ms);
  if (ended_file_) {
    if (stamp_of(options_.config.camera.source.substr(5)) == ended_file_) {
      set_link(false, ended_message_);
      return false;
    }
    ended_file_.reset();
  }
  try {
    source_ = camera::open_source(options_.config.camera);
    // A file that opens is there; a camera opens on its own thread, so it is up only once a
    // frame has come (acquire()).
    if (auto* file = dynamic_cast<camera::FileSource*>(source_.get())) {
      file_period_s_ = file->fps() > 0 ? 1.0 / file->fps() : 0.04;
      set_link(true, source_->describe());
    }
  } catch (const std::exception& e) {
    set_link(false, e.what());
    return false;
  }
  return true;
}

// The next frame into `frame`. For "sim" with wait_for_time, only once simulated time has
// reached the next frame's time; false when there is no frame (yet).
bool CameraFeed::acquire(cv::Mat& frame, bool wait_for_time, bool colour) {
  if (!ensure_source()) return false;
  if (sim_) {
    const auto p = true_position_();
    if (!p) return false;
    const double period = 1.0 / options_.sim_fps;
    if (wait_for_time) {
      if (p->t_s < next_sim_t_ - 1.0) next_sim_t_ = p->t_s;  // the emulator's clock went back
      if (p->t_s < next_sim_t_) return false;
      next_sim_t_ = (std::floor(p->t_s / period) + 1.0) * period;
    }
    renderer_->frame(p->x_m, p->y_m, frame);
    frame_t_s_ = p->t_s;
    return true;
  }
  if (file_period_s_ > 0 && dynamic_cast<camera::FileSource*>(source_.get())) {
    // A video file plays at its own frame rate, as a camera would deliver it.
    const auto now = Clock::now();
    if (now < next_file_frame_) return false;
    next_file_frame_ =
        std::max(now - std::chrono::seconds(1), next_file_frame_) +
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(file_period_s_));
  }
  const camera::ReadResult r = colour ? source_->read_colour(frame) : source_->read(frame);
  switch (r.status) {
    case camera::ReadStatus::frame:
      // Frames the map cannot take (another size than the reference) keep the link down: up
      // with every frame and down with its mapping, it flapped at the frame rate.
      if (unmappable_.empty()) set_link(true, source_->describe());
      return true;
    case camera::ReadStatus::unavailable:
      set_link(false, r.message.empty() ? source_->describe() + ": no frame" : r.message);
      return false;
    case camera::ReadStatus::end:
      ended_message_ = source_->describe() + ": " +
                       (r.message.empty() ? std::string("end of the stream") : r.message);
      set_link(false, ended_message_);
      if (file_) ended_file_ = stamp_of(options_.config.camera.source.substr(5));
      source_.reset();  // reopened at camera.retry_ms, once the file is a new one
      return false;
  }
  return false;
}

std::string CameraFeed::take_reference(cv::Mat& reference) {
  cv::Mat frame;
  bool got = false;
  for (int i = 0; i < 3 && !got; ++i) got = acquire(frame, false, true);
  if (!got) return last_link_message_.empty() ? std::string("no frame") : last_link_message_;
  if (frame.type() != CV_8UC3)
    spdlog::warn(
        "the reference frame from {} has no colour: no red obstacles can be told in it, "
        "so A_o is 0 (set camera.reference to a colour image of the arena)",
        describe_source());
  reference = as_bgr(frame);
  return {};
}

std::string CameraFeed::begin_map() {
  // The newest reference wins: one captured on request, then camera.reference, then the
  // rendered arena, then a frame taken now.
  cv::Mat reference = captured_reference_;
  if (reference.empty()) reference = file_reference_;
  if (reference.empty() && sim_) {
    if (!ensure_source()) return last_link_message_;
    reference = renderer_->reference();
  }
  if (reference.empty()) {
    const std::string why = take_reference(reference);
    if (!why.empty()) return "no frame to take as the reference: " + why;
    // The paper's reference has no robot in view; this one has it where it stands now, and
    // a red robot would count as an obstacle.
    spdlog::warn(
        "the run's reference is a frame taken at its start, with the robot in view (no "
        "camera.reference, none captured): capture one with the tray empty (the control "
        "socket's reference method) or set camera.reference");
  }
  unmappable_.clear();  // a new map, perhaps with another reference: its frames may fit
  try {
    map_ = std::make_unique<camera::CoverageMap>(settings_for(options_, sim_), reference);
  } catch (const std::exception& e) {
    return std::string("cannot map the camera's frames: ") + e.what();
  }
  return {};
}

void CameraFeed::execute(Command& c) {
  switch (c.op) {
    case Op::begin_run: {
      std::string why = begin_map();
      run_active_ = why.empty();
      // A run whose map could not begin has none: the last run's is not its map.
      if (!run_active_) map_.reset();
      map_shrink_ = 1;
      ++runs_begun_;
      png_cache_.reset();
      next_sim_t_ = 0.0;
      if (run_active_) post_areas();
      if (c.done)
        post([done = std::move(c.done), why] {
          done(why.empty() ? std::error_code{} : unavailable(), why);
        });
      return;
    }
    case Op::end_run: {
      run_active_ = false;
      // Outside runs no frame is mapped, so none is unmappable: a camera still read between
      // runs is up when it delivers.
      unmappable_.clear();
      mapped_until_s_.store(-1.0);
      std::string why;
      if (!map_) {
        why = "no coverage map: the camera did not run";
      } else if (!c.path.empty()) {
        try {
          camera::write_map_png(*map_, c.path, kRecordFileMode);  // a run record's map
        } catch (const std::exception& e) {
          why = e.what();
        }
      }
      std::optional<CoverageAreas> final_areas;
      if (map_) {
        post_areas();
        final_areas = map_areas();
        if (why.empty() && !c.path.empty()) {
          std::lock_guard lock(areas_mutex_);
          last_written_ = {c.path, *final_areas};
        }
      }
      if (c.end_done)
        post([done = std::move(c.end_done), why, final_areas] {
          done(why.empty() ? std::error_code{} : unavailable(), why, final_areas);
        });
      return;
    }
    case Op::reference: {
      std::string why;
      if (sim_) {
        if (!ensure_source()) why = last_link_message_;
      } else {
        cv::Mat frame;
        why = take_reference(frame);
        if (why.empty()) captured_reference_ = frame;
      }
      if (c.done)
        post([done = std::move(c.done), why] {
          done(why.empty() ? std::error_code{} : unavailable(), why);
        });
      return;
    }
    case Op::png: {
      std::vector<unsigned char> png;
      std::string why;
      int shrink = map_shrink_;
      if (!map_) {
        why = runs_begun_ == 0 ? "no run has started since the daemon started"
                               : "the last run's camera could not begin a map";
      } else if (png_cache_ && png_cache_->run == runs_begun_ &&
                 png_cache_->frames == map_->frames() && png_cache_->max_bytes == c.max_bytes) {
        png = png_cache_->png;
        shrink = png_cache_->shrink;
      } else {
        try {
          png = camera::map_png_within(*map_, c.max_bytes, shrink);
          map_shrink_ = shrink;
          png_cache_ = PngCache{runs_begun_, map_->frames(), c.max_bytes, shrink, png};
        } catch (const std::exception& e) {
          why = e.what();
        }
      }
      post([done = std::move(c.png_done), why, png = std::move(png), shrink]() mutable {
        done(why.empty() ? std::error_code{} : unavailable(), why, std::move(png), shrink);
      });
      return;
    }
  }
}

void CameraFeed::thread_main() {
  ensure_source();
  for (;;) {
    std::deque<Command> todo;
    bool quit = false;
    {
      std::unique_lock lock(mutex_);
      todo.swap(commands_);
      quit = quit_;
    }
    // On quit, pending commands still run (end_run writes the run's map); their results are
    // dropped by post() once the feed is stopped.
    for (auto& c : todo) execute(c);
    if (quit) return;

    bool mapped = false;
    if (run_active_ || (!sim_ && !file_)) {
      // Outside runs a camera is still read, so that its link state stays current.
      if (acquire(frame_, true) && run_active_ && map_) {
        try {
          const bool taken = map_->add_frame(frame_);
          if (sim_) mapped_until_s_.store(frame_t_s_);  // handled, taken or not
          if (taken) {
            mapped = true;
            if (!unmappable_.empty()) {
              unmappable_.clear();
              set_link(true, describe_source());
            }
          } else {
            // Down until a frame is taken again: C stays what it was (C_stale), and the time
            // counts in camera_down_s. Said at every such frame (set_link drops repeats): a
            // source reopened meanwhile has put the link up.
            unmappable_ = too_changed_message();
            set_link(false, unmappable_);
          }
        } catch (const std::exception& e) {
          const auto& cam = options_.config.camera;
          unmappable_ =
              cam.source + ": a frame the map cannot take: " + e.what() +
              (cam.reference.empty() ? std::string() : " (camera.reference " + cam.reference + ")");
          set_link(false, unmappable_);
        }
      }
    }
    if (mapped) {
      post_areas();
      continue;
    }
    // Nothing to do now: wait for a command, or a little (simulated time moves on meanwhile).
    std::unique_lock lock(mutex_);
    const auto wait = run_active_ || (!sim_ && !file_) ? std::chrono::milliseconds(1)
                                                       : std::chrono::milliseconds(200);
    cv_.wait_for(lock, wait, [this] { return quit_ || !commands_.empty(); });
  }
}

}  // namespace coverd::daemon
