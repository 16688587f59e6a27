// coverd's tools as a user meets them: usage, errors and exit codes, a drive, the benchmark,
// the sim and its coverage map.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "config/world.hpp"
#include "daemon/sim_map.hpp"
#include "emulator/truth.hpp"
#include "support/process.hpp"

namespace coverd {
namespace {

const std::string kCoverd = COVERD_BINARY_DIR "/coverd";

TEST(CoverdTools, HelpVersionAndUnknownCommands) {
  auto help = testing::run({kCoverd, "--help"});
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("drive"), std::string::npos);
  EXPECT_EQ(testing::run({kCoverd, "--version"}).code, 0);
  auto unknown = testing::run({kCoverd, "fly"});
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.err.find("unknown command 'fly'"), std::string::npos);
  EXPECT_EQ(testing::run({kCoverd}).code, 2);
  EXPECT_EQ(testing::run({kCoverd, "drive", "--help"}).code, 0);
  // Every subcommand's --help and --version (its required options not needed for either).
  const std::string version = testing::run({kCoverd, "--version"}).out;
  for (const std::vector<std::string>& sub : {std::vector<std::string>{"daemon"},
                                              {"demo"},
                                              {"sim"},
                                              {"measure"},
                                              {"metrics"},
                                              {"drive"},
                                              {"bench", "link"},
                                              {"bench", "camera"},
                                              {"bench", "planner"}}) {
    auto args = sub;
    args.insert(args.begin(), kCoverd);
    args.push_back("--version");
    const auto v = testing::run(args);
    EXPECT_EQ(v.code, 0) << sub[0] << ": " << v.err;
    EXPECT_EQ(v.out, version) << sub[0];
    args.back() = "--help";
    EXPECT_EQ(testing::run(args).code, 0) << sub[0];
  }
  EXPECT_EQ(testing::run({kCoverd, "bench", "--version"}).out, version);
  EXPECT_EQ(testing::run({kCoverd, "bench", "nothing"}).code, 2);
  // A stray word (here a folder whose --out was forgotten) is refused, not dropped.
  auto stray = testing::run({kCoverd, "sim", "--world", "/nonexistent/w.json", "/tmp/out"});
  EXPECT_EQ(stray.code, 2);
  EXPECT_NE(stray.err.find("unexpected argument '/tmp/out'"), std::string::npos) << stray.err;
  // Nor does a negative number pass for an unsigned one (it was read as 4294967295).
  auto negative = testing::run({kCoverd, "sim", "--world", "/nonexistent/w.json", "--seed", "-1"});
  EXPECT_EQ(negative.code, 2);
  EXPECT_NE(negative.err.find("--seed must be a number >= 0, not '-1'"), std::string::npos)
      << negative.err;
}

TEST(CoverdTools, DriveRejectsBadOptionsAndBadWorlds) {
  EXPECT_EQ(testing::run({kCoverd, "drive", "--speed", "500"}).code, 2);
  EXPECT_EQ(testing::run({kCoverd, "drive", "--clock", "warp"}).code, 2);
  EXPECT_EQ(testing::run({kCoverd, "drive", "--side-m", "abc"}).code, 2);
  // A speed the serial line cannot take is bad usage, named before any link is tried.
  for (const char* tool : {"drive", "bench"}) {
    std::vector<std::string> argv{kCoverd, tool};
    if (std::string(tool) == "bench") argv.push_back("link");
    argv.insert(argv.end(), {"--baud", "1234"});
    const auto baud = testing::run(argv);
    EXPECT_EQ(baud.code, 2) << tool;
    EXPECT_NE(baud.err.find("--baud must be"), std::string::npos) << baud.err;
  }
  auto missing = testing::run({kCoverd, "drive", "--world", "/nonexistent/w.json"});
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("/nonexistent/w.json"), std::string::npos) << missing.err;
}

TEST(CoverdTools, DriveOnAMissingDeviceFailsWithTheReason) {
  auto r = testing::run({kCoverd, "drive", "--device", "/dev/ttyNOPE9"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("/dev/ttyNOPE9"), std::string::npos) << r.err;
}

TEST(CoverdTools, DriveASquareOnTheBuiltInEmulator) {
  auto r = testing::run({kCoverd, "drive", "--clock", "lockstep"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("BIOS 5.01"), std::string::npos);
  EXPECT_NE(r.out.find("truth:"), std::string::npos);
}

TEST(CoverdTools, BenchLinkPrintsItsFiguresAsJson) {
  auto r = testing::run({kCoverd, "bench", "link", "--seconds", "1", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["cycles"].get<int>(), 10);
  EXPECT_GT(j["line_limit_hz"].get<double>(), 0.0);
  // At 38400 baud a D/H/N cycle is about 50 bytes: ~70 Hz is the line's limit.
  EXPECT_LT(j["cycle_hz"].get<double>(), j["line_limit_hz"].get<double>() * 1.02);
}

TEST(CoverdTools, BenchPlannerRunsMadeUpLayoutsAndSavesThem) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("coverd-bench-planner-" + std::to_string(::getpid()));
  auto r = testing::run({kCoverd, "bench", "planner", "--layouts", "2", "--first", "5", "--seeds",
                         "1", "--jobs", "2", "--save-worlds", dir.string(), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["layouts"].size(), 2U);
  EXPECT_EQ(j["layouts"][0]["name"], "generated-5");
  EXPECT_EQ(j["layouts"][1]["runs"].size(), 2U);  // ideal and seed 1
  EXPECT_EQ(j["ideal"]["runs"], 2);
  EXPECT_EQ(j["noisy"]["runs"], 2);
  EXPECT_GT(j["ideal"]["C_reachable_mean"].get<double>(), 80.0);
  EXPECT_GT(j["noisy"]["E_mean"].get<double>(), 1.0);
  EXPECT_GT(j["ideal"]["travel_share_mean"].get<double>(), 0.0);
  EXPECT_LT(j["ideal"]["travel_share_mean"].get<double>(), 0.5);
  // E in parts adds up to E: the planner's odometry is the run's D_a.
  for (const char* kind : {"ideal", "noisy"}) {
    const auto& parts = j[kind]["E_parts_mean"];
    const double sum = parts["strip"].get<double>() + parts["shift"].get<double>() +
                       parts["travel"].get<double>() + parts["other"].get<double>();
    EXPECT_NEAR(sum, j[kind]["E_mean"].get<double>(), 0.01) << kind << ": " << parts;
    EXPECT_GT(parts["strip"].get<double>(), parts["shift"].get<double>()) << kind;
  }
  EXPECT_GT(j["noisy"]["belief_error_final_mean_m"].get<double>(), 0.0);  // the noise drifts it
  EXPECT_EQ(j["noisy"]["unfinished"], 0);
  // The collisions are the runs' own, summed.
  int collisions = 0, without = 0;
  for (const auto& layout : j["layouts"])
    for (const auto& run : layout["runs"]) {
      if (run["seed"] == "ideal") continue;
      collisions += run["collisions"].get<int>();
      without += run["collisions"].get<int>() == 0 ? 1 : 0;
    }
  EXPECT_EQ(j["noisy"]["collisions"], collisions);
  EXPECT_EQ(j["noisy"]["runs_without_collisions"], without);
  // The saved layout is the one that ran: coverd sim reads it and gives the same figures.
  auto sim = testing::run(
      {kCoverd, "sim", "--world", (dir / "generated-6.json").string(), "--ideal", "--json"});
  ASSERT_EQ(sim.code, 0) << sim.err;
  const auto one = nlohmann::json::parse(sim.out);
  EXPECT_DOUBLE_EQ(one["E"].get<double>(), j["layouts"][1]["runs"][0]["E"].get<double>());
  // The mean missed floor by where it lies is the runs' own: the two ideal runs, in cm^2.
  auto sim5 = testing::run(
      {kCoverd, "sim", "--world", (dir / "generated-5.json").string(), "--ideal", "--json"});
  ASSERT_EQ(sim5.code, 0) << sim5.err;
  const auto five = nlohmann::json::parse(sim5.out);
  for (const char* where : {"across_x", "across_y", "corner", "open"}) {
    const double mean_cm2 =
        1e4 * (one["missed_m2"][where].get<double>() + five["missed_m2"][where].get<double>()) /
        2.0;
    EXPECT_NEAR(j["ideal"]["missed_cm2_mean"][where].get<double>(), mean_cm2, 1e-6) << where;
  }
  std::filesystem::remove_all(dir);
  EXPECT_EQ(testing::run({kCoverd, "bench", "planner", "--layouts", "0"}).code, 2);
  EXPECT_EQ(testing::run({kCoverd, "bench", "planner", "--jobs", "x"}).code, 2);
  // With no noisy runs their means are null, not zeros.
  auto ideal_only = testing::run(
      {kCoverd, "bench", "planner", "--layouts", "1", "--seeds", "0", "--jobs", "1", "--json"});
  ASSERT_EQ(ideal_only.code, 0) << ideal_only.err;
  const auto io = nlohmann::json::parse(ideal_only.out);
  EXPECT_EQ(io["noisy"]["runs"], 0);
  EXPECT_TRUE(io["noisy"]["C_reachable_mean"].is_null());
  EXPECT_TRUE(io["noisy"]["worst_C_reachable"].is_null());
  EXPECT_TRUE(io["ideal"]["E_mean"].is_number());
}

}  // namespace
}  // namespace coverd

namespace coverd {
namespace {

// The paper's section 6: C = 78.53 % (rounded to 79 % there), D_m = 5.88 m, E = 1.30 (1.29 in
// the paper, which used the rounded C).
TEST(CoverdTools, MetricsReproducesThePapersSectionSix) {
  auto r =
      testing::run({kCoverd, "metrics", "--at", "171008", "--ao", "20000", "--ar", "118586", "--da",
                    "6.00", "--floor-area", "0.3116", "--robot-width", "0.053", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["C"].get<double>(), 78.53, 0.005);
  EXPECT_NEAR(j["D_m"].get<double>(), 5.88, 0.005);
  EXPECT_NEAR(j["E"].get<double>(), 1.30, 0.005);
  auto human = testing::run({kCoverd, "metrics", "--at", "171008", "--ao", "20000", "--ar",
                             "118586", "--da", "6.00", "--floor-area", "0.3116"});
  EXPECT_EQ(human.code, 0);
  EXPECT_NE(human.out.find("78.53 %"), std::string::npos) << human.out;
}

TEST(CoverdTools, MetricsRefusesImpossibleFigures) {
  const std::vector<std::vector<std::string>> bad = {
      {"--at", "100", "--ao", "100", "--ar", "0", "--da", "1", "--floor-area", "1"},
      {"--at", "100", "--ao", "10", "--ar", "95", "--da", "1", "--floor-area", "1"},
      {"--at", "100", "--ao", "10", "--ar", "5", "--da", "-1", "--floor-area", "1"},
      {"--at", "100", "--ao", "10", "--ar", "5", "--da", "1", "--floor-area", "0"},
      {"--at", "100", "--ao", "10", "--ar", "5", "--da", "1"},
      {"--at", "inf", "--ao", "0", "--ar", "1", "--da", "1", "--floor-area", "1"},
      {"--at", "100", "--ao", "10", "--ar", "5", "--da", "inf", "--floor-area", "1"},
      {"--at", "100", "--ao", "10", "--ar", "5", "--da", "1", "--floor-area", "1", "--robot-width",
       "inf"},
      {"--at", "100", "--ao", "10", "--ar", "5", "--da", "1", "--floor-area", "1", "json"},
  };
  for (const auto& args : bad) {
    std::vector<std::string> argv{kCoverd, "metrics"};
    argv.insert(argv.end(), args.begin(), args.end());
    EXPECT_EQ(testing::run(argv).code, 2);
  }
}

}  // namespace
}  // namespace coverd

namespace coverd {
namespace {

TEST(CoverdTools, SimRunsAWorldAndWritesItsRecord) {
  const auto out =
      std::filesystem::temp_directory_path() / ("coverd-sim-test-" + std::to_string(::getpid()));
  std::filesystem::remove_all(out);
  auto r = testing::run({kCoverd, "sim", "--world", COVERD_SOURCE_DIR "/worlds/open-tray.json",
                         "--ideal", "--json", "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"C_true", "C_reachable_true", "D_a", "D_m", "E", "sim_s", "wall_s",
                          "landmarks", "subregions", "collisions"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["finished"].get<bool>());
  EXPECT_GT(j["C_reachable_true"].get<double>(), 90.0);
  EXPECT_LE(j["C_true"].get<double>(), j["C_reachable_true"].get<double>());
  // Where the distance went: the planner's odometry by motion adds up to the path driven.
  double driven = 0.0;
  for (const char* motion : {"strip", "shift", "travel", "other"})
    driven += j["planner"]["distance_m"][motion].get<double>();
  EXPECT_NEAR(driven, j["D_a"].get<double>(), 0.02 * j["D_a"].get<double>());
  // With ideal sensing the planner's belief stays within a few millimetres of the true centre.
  const auto& belief = j["belief_error_m"];
  EXPECT_LE(belief["final"].get<double>(), belief["max"].get<double>());
  EXPECT_LT(belief["max"].get<double>(), 0.005);
  // The reachable floor missed, by where it lies, adds up to what C_reachable_true leaves; on
  // the open tray nearly all of it lies against the walls the strips end at.
  double missed = 0.0;
  for (const char* where : {"across_x", "across_y", "corner", "open"})
    missed += j["missed_m2"][where].get<double>();
  const double reachable = j["reachable_area_m2"].get<double>();
  EXPECT_NEAR(missed, reachable * (1.0 - j["C_reachable_true"].get<double>() / 100.0), 1e-6);
  EXPECT_GT(j["missed_m2"]["across_x"].get<double>(), 0.8 * missed);
  // D_m of the open tray: 0.5625 m^2 / 0.053 m.
  EXPECT_NEAR(j["D_m"].get<double>(), 0.5625 / 0.053, 1e-6);
  std::ifstream summary(out / "summary.json");
  EXPECT_EQ(nlohmann::json::parse(summary)["C_true"], j["C_true"]);
  const auto trace_lines = [&out] {
    std::ifstream trace(out / "trace.jsonl");
    std::vector<std::string> lines;
    for (std::string line; std::getline(trace, line);) lines.push_back(line);
    return lines;
  };
  const auto lines = trace_lines();
  ASSERT_FALSE(lines.empty());
  EXPECT_TRUE(nlohmann::json::parse(lines.front()).contains("theta_deg"));
  // A second run into the same folder replaces the record: its trace is not appended to the
  // first run's.
  ASSERT_EQ(testing::run({kCoverd, "sim", "--world", COVERD_SOURCE_DIR "/worlds/open-tray.json",
                          "--ideal", "--out", out.string()})
                .code,
            0);
  EXPECT_EQ(trace_lines().size(), lines.size());
  std::filesystem::remove_all(out);
}

TEST(CoverdTools, SimRefusesAMissingWorld) {
  EXPECT_EQ(testing::run({kCoverd, "sim"}).code, 2);
  auto r = testing::run({kCoverd, "sim", "--world", "/nonexistent.json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/nonexistent.json"), std::string::npos);
}

}  // namespace
}  // namespace coverd

namespace coverd {
namespace {

int count_colour(const cv::Mat& image, daemon::Bgr c) {
  cv::Mat mask;
  cv::inRange(image, cv::Scalar(c.b, c.g, c.r), cv::Scalar(c.b, c.g, c.r), mask);
  return cv::countNonZero(mask);
}

// The paper's tray: its separator (y 0.49 to 0.75 m) must come out at the top of the image.
TEST(CoverdTools, SimDrawsTheTrueCoverageMap) {
  const auto out = std::filesystem::temp_directory_path() /
                   ("coverd-sim-map-test-" + std::to_string(::getpid()));
  std::filesystem::remove_all(out);
  auto r = testing::run({kCoverd, "sim", "--world", COVERD_SOURCE_DIR "/worlds/paper-tray.json",
                         "--ideal", "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(std::filesystem::exists(out / "map.png"));
  EXPECT_FALSE(std::filesystem::exists(out / "map.png.tmp.png"));
  const cv::Mat image = cv::imread((out / "map.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 750);
  EXPECT_EQ(image.rows, 750 + daemon::kMapCaptionPx);
  const cv::Mat map = image(cv::Rect(0, 0, 750, 750));
  const cv::Mat separator = map(cv::Rect(0, 0, 750, 250));  // world y 0.50 to 0.75 m
  EXPECT_EQ(count_colour(separator, daemon::kMapObstacle), 750 * 250);
  const cv::Mat floor = map(cv::Rect(0, 260, 750, 490));
  EXPECT_GT(count_colour(floor, daemon::kMapCoveredOnce), 0);
  EXPECT_GT(count_colour(floor, daemon::kMapObstacle), 0);  // the two blocks
  EXPECT_GT(count_colour(floor, daemon::kMapPath), 0);
  std::filesystem::remove_all(out);
}

TEST(CoverdTools, SimMapNamesTheFileItCannotWrite) {
  config::World world;
  world.width_m = world.height_m = 0.1;
  world.start = {0.05, 0.05, 0.0};
  emu::TruthMap truth(world, 0.0265);
  truth.add_pose(0.05, 0.05);
  for (const std::string file : {"/nonexistent-dir/map.png", "/tmp/map.unknown-format"}) {
    try {
      daemon::write_truth_map_png(truth, {{0.05, 0.05}}, file);
      ADD_FAILURE() << "no error for " << file;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace coverd
