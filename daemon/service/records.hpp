#pragma once
// Run records (PRODUCT.md, "Run record"): one folder per run under records.dir, holding
// summary.json (written whole or not at all: temporary file, fsync, rename), metrics.jsonl,
// odometry.jsonl and, in replay mode, trace.jsonl (JSON Lines, each line written by one
// write(2) on an O_APPEND descriptor).
//
// What a reader may meet: a finished record (any state but "running") is complete and never
// changes again. A record whose summary still says "running" (or has none) when the daemon
// starts was cut short: it is marked "interrupted", a torn last line (SIGKILL can cut a write
// at a page boundary) is cut off and a summary.json.tmp or map.png.tmp left by a kill is removed,
// all before the socket accepts. So after a start no JSON Lines file holds a line that does not
// parse; only while a killed daemon is down can the one record it was writing end in a partial
// line. A line that fails to be written (disk full, file size limit) is truncated away at once, and
// the file is written no further: each file is a whole prefix of the run.
//
// Expected failures (a full disk, a folder that is not writable) are values, not exceptions.
// Thread-bound: used by the io_context's thread only.

#include <sys/types.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "config/files.hpp"

namespace coverd::daemon {

// A JSON Lines file open for appending; one write per line.
class JsonLines {
 public:
  JsonLines() = default;
  std::error_code open(const std::filesystem::path& path);
  std::error_code append(const nlohmann::json& record);
  // Adds the newline. On a failed or short write the file is cut back to its size before
  // the line, so that it never ends in part of one.
  std::error_code append_line(std::string line);
  // Its lines on the disk (fdatasync): for the end of a run, before the summary that says the
  // record is complete. Nothing to do when closed.
  std::error_code sync();
  void close() { fd_.reset(); }
  explicit operator bool() const { return static_cast<bool>(fd_); }

 private:
  files::UniqueFd fd_;
  off_t size_ = 0;  // bytes of whole lines
};

// A run's files are the lab's own, not for every user on the machine: every file of a record
// (map.png too, which the camera thread writes) is created with this mode.
inline constexpr mode_t kRecordFileMode = 0640;

// The time now in UTC, as "2026-12-15T12:54:01Z".
std::string utc_timestamp();

// The run's files, open while it runs.
struct RunFiles {
  std::filesystem::path dir;
  JsonLines metrics;
  JsonLines odometry;
  JsonLines trace;  // replay mode only
};

class RunRecords {
 public:
  explicit RunRecords(std::filesystem::path dir) : dir_(std::move(dir)) {}

  const std::filesystem::path& dir() const { return dir_; }
  // Takes the folder for this daemon: an exclusive flock on it, held while this object lives,
  // the folder made if missing. Taken before anything is
  // marked, so a second daemon on the same folder cannot mark the first one's live run as
  // interrupted. Fails with errc::resource_unavailable_try_again when another daemon holds
  // it (`detail` names its pid), or with the error that kept the folder from being made or
  // locked (then no record can be written there either: each start will say why).
  std::error_code lock(std::string& detail);

  // Marks every record left "running" (or with no summary, or one that cannot be read, which
  // is kept as summary.json.unreadable) as "interrupted"; drops a partial last line from its
  // JSON Lines files and a summary.json.tmp or map.png.tmp. Returns the records it found so,
  // by id, with what went wrong in marking each ("" when nothing did) and a note (the kept
  // unreadable summary).
  struct Marked {
    std::string id;
    std::string problem;
    std::string note;
  };
  std::vector<Marked> mark_interrupted();

  // A fresh id ("20261215T125401Z", with "-2", "-3"... when taken), its folder, the open files
  // and a first summary saying "running". `with_trace` opens trace.jsonl too. On failure no
  // folder is left behind.
  std::error_code create(const std::string& name, const nlohmann::json& first_summary,
                         bool with_trace, std::string& id, RunFiles& run_files,
                         std::string& detail);

  // summary.json of run `id`, atomically.
  std::error_code write_summary(const std::string& id, const nlohmann::json& summary);

  // The runs' ids (their folders' names), oldest first; nothing is read from them.
  std::vector<std::string> ids() const;
  // Run `id`'s summary with its folder as "dir"; without a readable summary, one with state
  // "unknown".
  nlohmann::json summary(const std::string& id) const;

 private:
  std::filesystem::path dir_;
  files::UniqueFd lock_;
};

}  // namespace coverd::daemon
