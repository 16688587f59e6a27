#pragma once
// The true-pose trace (khepera-emu --trace, run records' trace.jsonl): one JSON object a line
// with t_s, x_m, y_m, theta_deg and the encoder counts left and right. Thread-bound.

#include <cstdio>
#include <filesystem>
#include <string>

#include "emulator/sim_robot.hpp"

namespace coverd::emu {

class TraceWriter {
 public:
  enum class Open { Append, Truncate };
  // Appends to `path` (or starts it afresh); throws std::system_error naming the file when it
  // cannot be opened.
  explicit TraceWriter(const std::filesystem::path& path, Open how = Open::Append);
  ~TraceWriter();
  TraceWriter(const TraceWriter&) = delete;
  TraceWriter& operator=(const TraceWriter&) = delete;

  void write(const SimRobot& robot);
  void flush();

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
};

// One trace record, without the newline.
std::string trace_record(const SimRobot& robot);

}  // namespace coverd::emu
