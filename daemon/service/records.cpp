#include "daemon/service/records.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <ctime>
#include <fstream>
#include <sstream>

#include "daemon/service/json_rpc.hpp"

namespace coverd::daemon {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::error_code last_error() {
  return {errno, std::system_category()};
}

std::string utc_stamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y%m%dT%H%M%SZ", &tm);
  return text;
}

std::optional<json> read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  try {
    return json::parse(in);
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

// Cuts a last line that has no newline (a write cut short); returns the last whole line.
std::string repair_jsonl(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const std::size_t end = text.rfind('\n');
  const std::size_t keep = end == std::string::npos ? 0 : end + 1;
  if (keep != text.size()) {
    std::error_code ignored;
    fs::resize_file(path, keep, ignored);
  }
  if (keep == 0) return {};
  const std::string_view whole(text.data(), keep - 1);  // without the final newline
  const std::size_t previous = whole.rfind('\n');
  return std::string(previous == std::string_view::npos ? whole : whole.substr(previous + 1));
}

}  // namespace

std::string utc_timestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

std::error_code JsonLines::open(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, kRecordFileMode);
  if (fd < 0) return last_error();
  fd_.reset(fd);
  struct stat st {};
  size_ = ::fstat(fd, &st) == 0 ? st.st_size : 0;
  return {};
}

std::error_code JsonLines::append(const json& record) {
  return append_line(rpc::dump(record));
}

std::error_code JsonLines::append_line(std::string line) {
  if (!fd_) return std::make_error_code(std::errc::bad_file_descriptor);
  line += '\n';
  if (auto ec = files::write_all(fd_.get(), line)) {
    // A full disk or RLIMIT_FSIZE (EFBIG) can take part of the line first: take it back.
    // Shrinking needs no space and is allowed over the size limit.
    [[maybe_unused]] const int cut = ::ftruncate(fd_.get(), size_);
    return ec;
  }
  size_ += static_cast<off_t>(line.size());
  return {};
}

std::error_code JsonLines::sync() {
  if (fd_ && ::fdatasync(fd_.get()) != 0) return last_error();
  return {};
}

std::error_code RunRecords::lock(std::string& detail) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) {
    detail = "cannot make records.dir " + dir_.string() + ": " + ec.message();
    return ec;
  }
  // The folder itself is locked: a lock file in it would be one more entry for the scripts
  // that list the runs.
  files::UniqueFd fd(::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0 || ::flock(fd.get(), LOCK_EX | LOCK_NB) != 0) {
    ec = std::error_code(errno, std::generic_category());
    if (ec == std::errc::resource_unavailable_try_again) {
      const std::string holder = files::describe_flock_holders(dir_.string());
      detail = "records.dir " + dir_.string() + " is in use by another coverd daemon" +
               (holder.empty() ? std::string() : " (" + holder + ")");
    } else {
      detail = "cannot lock records.dir " + dir_.string() + ": " + ec.message();
    }
    return ec;
  }
  lock_ = std::move(fd);
  return {};
}

std::vector<RunRecords::Marked> RunRecords::mark_interrupted() {
  std::vector<Marked> marked;
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) return marked;
  for (const auto& entry : fs::directory_iterator(dir_, ec)) {
    if (!entry.is_directory()) continue;
    const fs::path summary_path = entry.path() / "summary.json";
    // Killed while writing a summary or the map: the rename did not happen, the file is the
    // old one (or none).
    std::error_code ignored;
    for (const char* tmp : {"summary.json.tmp", "map.png.tmp"})
      fs::remove(entry.path() / tmp, ignored);
    std::error_code exists_ec;
    const bool had_summary = fs::exists(summary_path, exists_ec);
    auto summary = read_json(summary_path);
    if (summary && summary->is_object() && summary->value("state", "") != "running") continue;
    const std::string id = entry.path().filename().string();
    Marked found{id, {}, {}};
    if (had_summary && !(summary && summary->is_object())) {
      // Not JSON (a disk error, a hand edit): whatever it says is kept, not written over.
      const fs::path kept = entry.path() / "summary.json.unreadable";
      std::error_code rename_ec;
      fs::rename(summary_path, kept, rename_ec);
      found.note = rename_ec
                       ? "its summary.json cannot be read, nor kept aside: " + rename_ec.message()
                       : "its summary.json could not be read; it is kept as " + kept.string();
      if (rename_ec) {
        found.problem = found.note;
        marked.push_back(std::move(found));
        continue;
      }
    }
    json s = summary && summary->is_object() ? *summary : json::object();
    s["run"] = s.value("run", id);
    s["state"] = "interrupted";
    s["reason"] = "the daemon ended during the run; found unfinished at the next start";
    for (const char* file : {"odometry.jsonl", "trace.jsonl"}) repair_jsonl(entry.path() / file);
    // The last metrics line tells how far the run got.
    const std::string last = repair_jsonl(entry.path() / "metrics.jsonl");
    try {
      if (!last.empty()) {
        const json m = json::parse(last);
        for (const char* key : {"t_s", "C", "C_stale", "D_a", "D_m", "E", "A_t", "A_o", "A_r"})
          if (m.contains(key)) s[key] = m[key];
      }
    } catch (const json::exception&) {
    }
    if (const auto write_ec =
            files::write_file_atomically(summary_path, rpc::dump(s) + "\n", kRecordFileMode))
      found.problem = "cannot write " + summary_path.string() + ": " + write_ec.message();
    marked.push_back(std::move(found));
  }
  std::sort(marked.begin(), marked.end(),
            [](const Marked& a, const Marked& b) { return a.id < b.id; });
  return marked;
}

std::error_code RunRecords::create(const std::string& name, const json& first_summary,
                                   bool with_trace, std::string& id, RunFiles& run_files,
                                   std::string& detail) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) {
    detail = "cannot create " + dir_.string() + ": " + ec.message();
    return ec;
  }
  const std::string stamp = utc_stamp();
  fs::path folder;
  for (int n = 1;; ++n) {
    id = n == 1 ? stamp : stamp + "-" + std::to_string(n);
    folder = dir_ / id;
    if (fs::create_directory(folder, ec)) break;
    if (ec) {
      detail = "cannot create " + folder.string() + ": " + ec.message();
      return ec;
    }
  }
  json summary = first_summary;
  summary["run"] = id;
  summary["name"] = name;
  summary["state"] = "running";
  // No half-made record stays behind to be listed (and marked interrupted) later.
  auto fail = [&](std::error_code error, const std::string& what) {
    detail = what + ": " + error.message();
    run_files = RunFiles{};
    std::error_code ignored;
    fs::remove_all(folder, ignored);
    return error;
  };
  if ((ec = files::write_file_atomically(folder / "summary.json", rpc::dump(summary) + "\n",
                                         kRecordFileMode)))
    return fail(ec, "cannot write " + (folder / "summary.json").string());
  run_files.dir = folder;
  for (auto [lines, file] : {std::pair{&run_files.metrics, "metrics.jsonl"},
                             std::pair{&run_files.odometry, "odometry.jsonl"},
                             std::pair{&run_files.trace, "trace.jsonl"}}) {
    if (lines == &run_files.trace && !with_trace) continue;
    if ((ec = lines->open(folder / file)))
      return fail(ec, "cannot open " + (folder / file).string());
  }
  return {};
}

std::error_code RunRecords::write_summary(const std::string& id, const json& summary) {
  return files::write_file_atomically(dir_ / id / "summary.json", rpc::dump(summary) + "\n",
                                      kRecordFileMode);
}

std::vector<std::string> RunRecords::ids() const {
  std::vector<std::string> ids;
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) return ids;
  for (const auto& entry : fs::directory_iterator(dir_, ec))
    if (entry.is_directory()) ids.push_back(entry.path().filename().string());
  std::sort(ids.begin(), ids.end());
  return ids;
}

json RunRecords::summary(const std::string& id) const {
  const fs::path folder = dir_ / id;
  auto summary = read_json(folder / "summary.json");
  if (!summary || !summary->is_object()) summary = json{{"run", id}, {"state", "unknown"}};
  (*summary)["dir"] = folder.string();
  return std::move(*summary);
}

}  // namespace coverd::daemon
