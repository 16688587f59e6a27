#pragma once
// The seam between the daemon and the camera: where the coverage areas A_t, A_o, A_r (pixels
// of the deskewed map, eq. 8) and the false-colour map come from. A camera-backed feed runs
// its frame source and coverage map on a thread of its own and hands results to the daemon by
// posting them to the io_context's executor; NoCameraFeed stands for camera.source "none" (or
// a source this build cannot open): no areas, so C and E are null and D_a comes from odometry.
//
// Every function is called on the io_context's thread and every callback is delivered there.

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "khepera/asio.hpp"

namespace coverd::daemon {

struct CoverageAreas {
  double total_px = 0.0;     // A_t
  double obstacle_px = 0.0;  // A_o
  double covered_px = 0.0;   // A_r
  // Frames mapped into this run's map: with none, A_r says nothing of the run (no C yet).
  std::size_t frames = 0;
};

// Where the robot truly is (replay mode: the built-in emulator's truth), in world metres at
// simulated time t_s.
struct TruePosition {
  double t_s = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
};
// Thread-safe: the feed calls it from its own thread. nullopt when unknown.
using TruePositionFn = std::function<std::optional<TruePosition>()>;

struct FeedEvents {
  std::function<void(const CoverageAreas&)> on_areas;                // a newer map is in
  std::function<void(bool up, const std::string& message)> on_link;  // the camera came or went
};

class CoverageFeed {
 public:
  using Done = std::function<void(std::error_code, const std::string& message)>;
  // The run's map's final areas (none when it had no map), which its map.png shows.
  using EndDone = std::function<void(std::error_code, const std::string& message,
                                     std::optional<CoverageAreas> final_areas)>;
  // The PNG, and by how much the map was shrunk on each side to fit (1: whole).
  using PngDone = std::function<void(std::error_code, const std::string& message,
                                     std::vector<unsigned char>, int shrink)>;

  virtual ~CoverageFeed() = default;
  // Replay mode: the emulator's true position, for a rendered camera. Before start().
  virtual void set_true_position(TruePositionFn) {}
  // Starts the feed's thread; events arrive from then on.
  virtual void start(FeedEvents events) = 0;
  // Stops and joins the thread; no event is delivered afterwards.
  virtual void stop() = 0;

  // Whether a camera is configured at all ("none": false).
  virtual bool configured() const = 0;
  // "up", "down" or "none", for status.
  virtual std::string link_state() const = 0;
  // A new run: an empty map (and, by the camera's policy, a fresh reference frame).
  virtual void begin_run(Done done) = 0;
  // The run is over: no more frames into the map (it stays, for map_png). With a non-empty
  // `map_path`, the final false-colour map is written there (even when stop() follows at once);
  // `done` (may be empty) says whether it was, with the areas of the map as written.
  virtual void end_run(std::string map_path, EndDone done) = 0;
  // After stop(): the areas of the map that end_run wrote to `map_path`, for a run whose end
  // was not answered because stop() came first (the daemon's exit). None if it wrote none.
  virtual std::optional<CoverageAreas> written_areas(const std::string& /*map_path*/) const {
    return std::nullopt;
  }
  // Capture a new reference frame (no run active).
  virtual void capture_reference(Done done) = 0;
  // The current false-colour map as PNG bytes, at most `max_bytes` of them: a map whose PNG
  // would be larger is shrunk (camera::map_png_within).
  virtual void map_png(std::size_t max_bytes, PngDone done) = 0;
  // Replay mode's rendered camera, during a run: whether its map lags the robot's true time by
  // more than two frames (any thread). A lockstep run waits for it to catch up.
  virtual bool behind() const { return false; }
};

// camera.source "none", or a source that is not available: C is absent.
class NoCameraFeed final : public CoverageFeed {
 public:
  // `configured` false for "none"; true with `why` saying why the configured source is missing.
  NoCameraFeed(bool configured, std::string why) : configured_(configured), why_(std::move(why)) {}

  void start(FeedEvents events) override;
  void stop() override {}
  bool configured() const override { return configured_; }
  std::string link_state() const override { return configured_ ? "down" : "none"; }
  void begin_run(Done done) override { done({}, ""); }
  void end_run(std::string map_path, EndDone done) override;
  void capture_reference(Done done) override;
  void map_png(std::size_t max_bytes, PngDone done) override;

 private:
  bool configured_;
  std::string why_;
};

}  // namespace coverd::daemon
