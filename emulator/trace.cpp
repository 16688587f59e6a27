#include "emulator/trace.hpp"

#include <cerrno>
#include <cmath>
#include <numbers>
#include <system_error>

namespace coverd::emu {

std::string trace_record(const SimRobot& robot) {
  const TruePose pose = robot.pose();
  const auto counts = robot.counters();
  char line[192];
  const int n = std::snprintf(
      line, sizeof line,
      R"({"t_s":%.4f,"x_m":%.6f,"y_m":%.6f,"theta_deg":%.4f,"left":%d,"right":%d})", robot.time_s(),
      pose.x_m, pose.y_m, pose.theta_rad * 180.0 / std::numbers::pi, counts[0], counts[1]);
  return std::string(line, static_cast<std::size_t>(n));
}

TraceWriter::TraceWriter(const std::filesystem::path& path, Open how)
    : file_(std::fopen(path.c_str(), how == Open::Append ? "a" : "w")), path_(path.string()) {
  if (!file_) throw std::system_error(errno, std::system_category(), "cannot open " + path_);
}

TraceWriter::~TraceWriter() {
  if (file_) std::fclose(file_);
}

void TraceWriter::write(const SimRobot& robot) {
  const std::string line = trace_record(robot);
  std::fwrite(line.data(), 1, line.size(), file_);
  std::fputc('\n', file_);
  std::fflush(file_);  // a killed emulator loses no record
}

void TraceWriter::flush() {
  std::fflush(file_);
}

}  // namespace coverd::emu
