// khepera-emu as a user meets it: flags, errors, the ready line, the link, signals.

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <boost/asio/io_context.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "khepera/driver.hpp"
#include "khepera/serial_link.hpp"
#include "support/process.hpp"
#include "support/run.hpp"

namespace coverd {
namespace {

namespace fs = std::filesystem;
const std::string kEmu = COVERD_BINARY_DIR "/khepera-emu";
const std::string kWorld = COVERD_SOURCE_DIR "/worlds/paper-tray.json";

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("coverd-emu-test-" + std::to_string(::getpid()) +
                                               "-" + std::to_string(counter++));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
  static inline int counter = 0;
};

TEST(KheperaEmu, HelpAndVersionExitZero) {
  auto help = testing::run({kEmu, "--help"});
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--fault SPEC"), std::string::npos);
  auto version = testing::run({kEmu, "--version"});
  EXPECT_EQ(version.code, 0);
  EXPECT_EQ(version.out.rfind("khepera-emu ", 0), 0u);
}

TEST(KheperaEmu, BadUsageExitsTwoWithAReason) {
  TempDir dir;
  const std::string link = (dir.path / "k").string();
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"--link", link}, "--world"},
      {{"--world", kWorld}, "--link"},
      {{"--world", kWorld, "--link", link, "--clock", "fast"}, "--clock"},
      {{"--world", kWorld, "--link", link, "--fault", "explode=0.1"}, "unknown kind 'explode'"},
      {{"--world", kWorld, "--link", link, "--fault", "drop=2"}, "RATE"},
      {{"--world", kWorld, "--link", link, "--fault", "disconnect@5:inf"}, "from 0 to 86400"},
      {{"--world", kWorld, "--link", link, "--fault", "delay=0.1:1e13"}, "from 0 to 86400"},
      {{"--world", kWorld, "--link", link, "--speedup", "0"}, "--speedup"},
      {{"--world", kWorld, "--link", link, "--speedup", "inf"}, "--speedup"},
      {{"--world", kWorld, "--link", link, "--ir-noise", "nan"}, "noise"},
      {{"--world", kWorld, "--link", link, "--odometry-noise", "-0.1"}, "noise"},
      {{"--world", kWorld, "--link", link, "--frobnicate"}, "frobnicate"},
      {{"--world", kWorld, "--link", link, "stray"}, "unexpected argument 'stray'"},
      {{"--world", kWorld, "--link", link, "--seed", "-1"}, "--seed must be a number >= 0"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> argv{kEmu};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    auto r = testing::run(argv);
    EXPECT_EQ(r.code, 2) << c.says;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
  }
}

TEST(KheperaEmu, ABadWorldFileNamesTheFileAndTheKey) {
  TempDir dir;
  const auto world = dir.path / "bad.json";
  std::ofstream(world) << R"({"arena": {"width_m": 0.75, "height_m": 0.75},
    "obstacles": [{"rect": [0.1, 0.1, 0.1]}], "start": {"x_m": 0.1, "y_m": 0.5, "theta_deg": 0}})";
  auto r = testing::run({kEmu, "--world", world.string(), "--link", (dir.path / "k").string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("obstacles[0].rect"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path / "k"));
}

TEST(KheperaEmu, RefusesToReplaceAFileThatIsNotASymlink) {
  TempDir dir;
  const auto precious = dir.path / "precious";
  std::ofstream(precious) << "keep me";
  auto r = testing::run({kEmu, "--world", kWorld, "--link", precious.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a symlink"), std::string::npos) << r.err;
  std::ifstream in(precious);
  std::string content;
  std::getline(in, content);
  EXPECT_EQ(content, "keep me");
}

TEST(KheperaEmu, ReadyLineLinkAnswersAndCleanExitOnSigterm) {
  TempDir dir;
  // A quote and a backslash in the link's name: the ready line is still JSON.
  const std::string link = (dir.path / "khe\"pe\\ra").string();
  const std::string trace = (dir.path / "trace.jsonl").string();
  auto child = testing::spawn(
      {kEmu, "--world", kWorld, "--link", link, "--clock", "lockstep", "--trace", trace});
  const std::string ready_line = child.first_line(std::chrono::seconds(10));
  const auto ready = nlohmann::json::parse(ready_line);
  EXPECT_EQ(ready_line.rfind("{\"event\":\"ready\",\"tty\":", 0), 0u)
      << "the order PRODUCT.md gives: " << ready_line;
  EXPECT_EQ(ready["event"], "ready");
  EXPECT_EQ(ready["link"], link);
  ASSERT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(fs::read_symlink(link).string(), ready["tty"].get<std::string>());

  // Talk to it as a client would: the production driver over the link.
  boost::asio::io_context io;
  khepera::Driver driver(io.get_executor(),
                         std::make_unique<khepera::SerialOpener>(io.get_executor(), link, 38400),
                         {});
  ASSERT_FALSE(testing::run(io, driver.connect())) << driver.last_error();
  auto version = testing::run(io, driver.read_version());
  ASSERT_FALSE(version.error);
  EXPECT_EQ(version.value.bios, "5.01");
  for (int i = 0; i < 10; ++i) ASSERT_FALSE(testing::run(io, driver.read_encoders()).error);
  driver.close();

  std::string err;
  EXPECT_EQ(child.finish(SIGTERM, nullptr, &err), 0) << err;
  EXPECT_FALSE(fs::exists(link)) << "the link is removed at exit";
  // Lockstep: one record at start and one per H, each a JSON object with the documented keys.
  std::ifstream in(trace);
  std::string line;
  int records = 0;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    for (const char* key : {"t_s", "x_m", "y_m", "theta_deg", "left", "right"})
      EXPECT_TRUE(j.contains(key)) << key;
    ++records;
  }
  EXPECT_EQ(records, 11);
}

}  // namespace
}  // namespace coverd
