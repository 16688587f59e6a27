// coverd sim: one coverage run with the planner and the emulator's physics in one process.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "config/error.hpp"
#include "config/files.hpp"
#include "daemon/cli.hpp"
#include "daemon/sim_map.hpp"
#include "daemon/sim_run.hpp"
#include "daemon/tools.hpp"
#include "emulator/trace.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

constexpr const char* kSimUsage =
    "Usage: coverd sim --world FILE [--out DIR] [--seed N] [--ideal] [--budget-s S] [--json]\n"
    "\n"
    "Runs the coverage planner on the emulator's physics in one process, at the daemon's 50 Hz\n"
    "control rate, as fast as the CPU allows, and prints the true coverage (from the true pose,\n"
    "on a 1 mm grid): C_true of the free floor, C_reachable_true of the floor a disc of the\n"
    "robot's size can reach (the paper's section 7), where the reachable floor missed lies\n"
    "(within the robot's radius, straight along the axes, of a wall or face across x only,\n"
    "across y only, both - corners and slanted faces - or in open floor: missed_m2 in the JSON;\n"
    "the planner's strips run along x, so across x is where they end), D_a from odometry, D_m =\n"
    "floor / diameter and E = D_a / (D_m x C), the collisions (times the body was driven into\n"
    "a wall or an obstacle, beyond touching), how far the planner's belief of its position was\n"
    "off the true one, and where its odometry distance went (strips, shifts, travel). Default\n"
    "noise is realistic (IR noise 3 %, encoder noise 0.5 %, wheels slipping at contact);\n"
    "--ideal turns the noise off. --out DIR writes summary.json, trace.jsonl (the true pose\n"
    "every cycle) and map.png, the true coverage map: one pixel a 1 mm cell, world y up, floor\n"
    "covered once (green) or twice or more (dark green), reachable floor missed (red), floor\n"
    "the robot cannot reach (grey), obstacles (dark blue), the true centre path (white), and\n"
    "C_true and C_reachable in a caption. They replace an earlier run's files in DIR.";

nlohmann::json to_json(const SimSummary& s) {
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); };
  return {{"finished", s.finished},
          {"C_true", number(s.c_true)},
          {"C_reachable_true", number(s.c_reachable_true)},
          {"repeated_share", number(s.repeated_share)},
          {"D_a", s.d_a_m},
          {"D_m", number(s.d_m_m)},
          {"E", number(s.e)},
          {"floor_area_m2", s.floor_area_m2},
          {"reachable_area_m2", s.reachable_area_m2},
          {"missed_m2",
           {{"across_x", s.missed.across_x_m2},
            {"across_y", s.missed.across_y_m2},
            {"corner", s.missed.corner_m2},
            {"open", s.missed.open_m2}}},
          {"sim_s", s.sim_s},
          {"wall_s", s.wall_s},
          {"landmarks", s.planner.landmarks.size()},
          {"subregions", s.planner.subregions.size()},
          {"collisions", s.collisions},
          {"contacts", s.contacts},
          {"belief_error_m", {{"final", s.belief_error_final_m}, {"max", s.belief_error_max_m}}},
          {"planner",
           {{"stalls", s.planner.stalls},
            {"heading_fixes", s.planner.heading_fixes},
            {"curvature_rad_per_m", s.planner.curvature},
            {"turn_scale", s.planner.turn_scale},
            {"ir_noise", s.planner.ir_noise},
            {"spacing_m", s.planner.spacing_m},
            {"distance_m",
             {{"strip", s.planner.strip_m},
              {"shift", s.planner.shift_m},
              {"travel", s.planner.travel_m},
              {"other", s.planner.other_m}}}}}};
}

// summary.json appears whole or not at all.
void write_atomically(const fs::path& path, const std::string& text) {
  if (const std::error_code ec = files::write_file_atomically(path, text + "\n"))
    throw std::runtime_error("cannot write " + path.string() + ": " + ec.message());
}

}  // namespace

int run_sim(int argc, char** argv) {
  std::string world_path, out_dir;
  unsigned seed = 1;
  double budget_s = 3600;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("world", po::value(&world_path)->required()->value_name("FILE"),
                     "world file (JSON)")("out", po::value(&out_dir)->value_name("DIR"),
                                          "write summary.json, trace.jsonl and map.png into DIR")(
      "seed", po::value(&seed)->default_value(1), "seed for the sensor and encoder noise")(
      "ideal", "no sensor or encoder noise")(
      "budget-s", po::value(&budget_s)->default_value(3600, "3600")->value_name("S"),
      "simulated seconds after which the run is cut")("json", "print the summary as JSON");
  po::variables_map vm;
  if (auto code = cli::parse_options("sim", kSimUsage, desc, argc, argv, vm)) return *code;
  if (!(budget_s > 0)) return cli::usage_error("sim", "--budget-s must be > 0");

  SimOptions options;
  try {
    options.world = config::load_world(world_path);
    config::check_start_clearance(options.world, options.robot.radius_m(), world_path);
  } catch (const config::InputError& e) {
    std::fprintf(stderr, "coverd sim: %s\n", e.what());
    return cli::kBadInput;
  }
  options.seed = seed;
  options.budget_s = budget_s;
  options.model = sim_noise(vm.count("ideal") > 0);
  std::unique_ptr<emu::TraceWriter> trace;
  std::vector<Eigen::Vector2d> path_m;  // the true centre, for map.png
  try {
    if (!out_dir.empty()) {
      fs::create_directories(out_dir);
      // One run's record: its summary and map replace an earlier run's, and so does the trace.
      // The earlier ones go first, so that a run that fails leaves no summary of another run
      // beside its own partial trace.
      for (const char* file : {"summary.json", "map.png"}) {
        const fs::path earlier = fs::path(out_dir) / file;
        std::error_code ec;
        if (fs::is_regular_file(earlier, ec)) fs::remove(earlier);
      }
      trace = std::make_unique<emu::TraceWriter>(fs::path(out_dir) / "trace.jsonl",
                                                 emu::TraceWriter::Open::Truncate);
      path_m.emplace_back(options.world.start.x_m, options.world.start.y_m);
      options.on_cycle = [&](const emu::SimRobot& robot) {
        trace->write(robot);
        path_m.emplace_back(robot.pose().x_m, robot.pose().y_m);
      };
      options.on_finish = [&](const emu::TruthMap& truth) {
        write_truth_map_png(truth, path_m, (fs::path(out_dir) / "map.png").string());
      };
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coverd sim: %s\n", e.what());
    return cli::kRuntimeFailure;
  }

  SimSummary s;
  nlohmann::json summary;
  try {
    s = run_simulation(options);
    summary = to_json(s);
    if (!out_dir.empty()) write_atomically(fs::path(out_dir) / "summary.json", summary.dump(2));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coverd sim: %s\n", e.what());
    return cli::kRuntimeFailure;
  }
  if (vm.count("json")) {
    std::cout << summary.dump() << '\n';
  } else {
    std::printf("%s after %.1f s simulated (%.2f s wall)\n",
                s.finished ? "finished" : "cut at the budget", s.sim_s, s.wall_s);
    std::printf("C_true %.2f %%, C_reachable_true %.2f %%, repeated %.1f %%\n", s.c_true,
                s.c_reachable_true, 100 * s.repeated_share);
    std::printf("reachable floor missed: %s\n", describe(s.missed).c_str());
    std::printf("D_a %.2f m, D_m %.2f m, E %.3f\n", s.d_a_m, s.d_m_m, s.e);
    std::printf("odometry: strips %.2f m, shifts %.2f m, travel %.2f m, other %.2f m\n",
                s.planner.strip_m, s.planner.shift_m, s.planner.travel_m, s.planner.other_m);
    std::printf("the planner's belief %.1f mm off the true centre at the end, %.1f mm at most\n",
                1000 * s.belief_error_final_m, 1000 * s.belief_error_max_m);
    std::printf("%zu landmarks, %zu subregions, %d collisions (%d touches)\n",
                s.planner.landmarks.size(), s.planner.subregions.size(), s.collisions, s.contacts);
  }
  return cli::kOk;
}

}  // namespace coverd::daemon
