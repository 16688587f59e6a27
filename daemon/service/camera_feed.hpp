#pragma once
// The camera-backed CoverageFeed (camera.source "sim", "file:PATH", "v4l2:/dev/videoN"): a
// thread of its own reads frames, ORs them into the incremental coverage map (camera/) while a
// run is active, and posts A_t, A_o, A_r, link changes and PNG maps to the io_context.
//
// "sim" is the rendered camera of replay mode: the renderer draws the robot where the built-in
// emulator says it truly is (true_position(), a mutex-guarded copy the emulator's thread keeps,
// the one the service reads for trace.jsonl), one frame every 1/sim_fps of simulated time.
// Frames are taken at the latest true pose: when the run goes faster than the renderer, they
// grow sparser in simulated time. A lockstep run waits while the map is more than two frames
// behind the robot (behind()), so they are never sparser than that, however loaded the
// machine; a run on a clock of its own does not wait.
//
// Reference frame (eq. 2), the newest first: the last one captured with capture_reference()
// (in colour, read_colour()), camera.reference (a file, read at construction), for "sim" the
// renderer's empty tray, and otherwise a fresh frame at the run's start.
//
// Threading: the io thread hands commands to the camera thread through a small queue (a mutex
// held only to push or to swap the queue, never while a frame is read or mapped); the camera
// thread posts every result to the io_context's executor. Areas are coalesced: at most one post
// in flight, carrying the latest areas when it runs. No callback runs after stop().

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <thread>

#include "config/config.hpp"
#include "config/world.hpp"
#include "daemon/service/coverage_feed.hpp"

namespace coverd::camera {
class CoverageMap;
class FrameSource;
class Renderer;
}  // namespace coverd::camera

namespace coverd::daemon {

struct CameraFeedOptions {
  config::Config config;  // camera.*, and source for messages
  config::World world;    // "sim": the tray the renderer draws
  double sim_fps = 20.0;  // "sim": frames per second of simulated time
};

class CameraFeed final : public CoverageFeed {
 public:
  // Checks the settings (camera.corners required but for "sim", camera.reference readable).
  // Throws config::InputError naming the file and key.
  CameraFeed(asio::any_io_executor ex, CameraFeedOptions options);
  ~CameraFeed() override;

  void set_true_position(TruePositionFn fn) override;
  void start(FeedEvents events) override;
  void stop() override;
  bool configured() const override { return true; }
  std::string link_state() const override { return link_up_ ? "up" : "down"; }
  void begin_run(Done done) override;
  void end_run(std::string map_path, EndDone done) override;
  void capture_reference(Done done) override;
  void map_png(std::size_t max_bytes, PngDone done) override;
  bool behind() const override;
  std::optional<CoverageAreas> written_areas(const std::string& map_path) const override;

 private:
  enum class Op { begin_run, end_run, reference, png };
  struct Command {
    Op op;
    Done done;
    PngDone png_done;
    std::string path;
    std::size_t max_bytes = 0;  // Op::png
    EndDone end_done;           // Op::end_run
  };

  void push(Command c);
  void thread_main();
  void execute(Command& c);
  // Camera thread. `colour`: a frame for a reference, read in colour (FrameSource::read_colour).
  bool acquire(cv::Mat& frame, bool wait_for_time, bool colour = false);
  std::string take_reference(cv::Mat& reference);  // a frame now, as BGR; or why there is none
  bool ensure_source();                            // camera thread
  void set_link(bool up, const std::string& message);
  std::string describe_source() const;  // camera thread: the source, as its link messages name it
  // Camera thread: why frames that differ over too much of the map are left out of it.
  std::string too_changed_message() const;
  CoverageAreas map_areas() const;  // map_'s, camera thread
  void post_areas();
  void post(std::function<void()> f);
  std::string begin_map();  // camera thread: "" or what went wrong

  asio::any_io_executor ex_;
  CameraFeedOptions options_;
  bool sim_ = false;
  bool file_ = false;
  cv::Mat file_reference_;  // camera.reference

  // io thread
  FeedEvents events_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(false);
  bool link_up_ = false;

  // shared: commands
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Command> commands_;
  bool quit_ = false;
  TruePositionFn true_position_;  // set before start()

  // shared: the latest areas, and those of the last map end_run wrote, with its path: the run
  // whose end the daemon's exit may leave unanswered (any earlier one falls back to the last
  // areas posted)
  mutable std::mutex areas_mutex_;
  CoverageAreas latest_areas_;
  std::optional<std::pair<std::string, CoverageAreas>> last_written_;
  std::atomic<bool> areas_pending_{false};

  // camera thread
  std::thread thread_;
  std::unique_ptr<camera::FrameSource> source_;
  std::unique_ptr<camera::Renderer> renderer_;
  std::unique_ptr<camera::CoverageMap> map_;
  int map_shrink_ = 1;  // the map reply's last shrink: where this run's next one begins
  // The last map PNG, answered again while the map has taken no frame since: many pages
  // polling /map.png (or a client asking in a loop) cost one encoding a frame, not one each.
  struct PngCache {
    std::uint64_t run = 0;
    std::size_t frames = 0;
    std::size_t max_bytes = 0;
    int shrink = 1;
    std::vector<unsigned char> png;
  };
  std::optional<PngCache> png_cache_;
  std::uint64_t runs_begun_ = 0;
  cv::Mat captured_reference_;
  cv::Mat frame_;
  bool run_active_ = false;
  double frame_t_s_ = 0.0;  // "sim": the robot time of the frame acquired last
  std::string unmappable_;  // why the last frame read could not be mapped ("" when it could)
  // "sim": the robot time of the last frame in the run's map; negative: none yet, or no run.
  std::atomic<double> mapped_until_s_{-1.0};
  bool thread_link_up_ = false;
  bool link_reported_ = false;
  std::string last_link_message_;
  double next_sim_t_ = 0.0;
  std::chrono::steady_clock::time_point next_open_{};
  std::chrono::steady_clock::time_point next_file_frame_{};
  double file_period_s_ = 0.04;
  // A video file that played to its end stays "down" until the file at its path is a
  // different one (re-created or rewritten: another inode, size or mtime), checked every
  // camera.retry_ms; replaying the same recording would only feed the map old frames again.
  struct FileStamp {
    std::uintmax_t dev = 0, ino = 0, size = 0;
    std::int64_t mtime_ns = 0;
    bool operator==(const FileStamp&) const = default;
  };
  static std::optional<FileStamp> stamp_of(const std::string& path);
  std::optional<FileStamp> ended_file_;
  std::string ended_message_;
};

}  // namespace coverd::daemon
