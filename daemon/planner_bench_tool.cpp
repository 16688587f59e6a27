// coverd bench planner: the planner on tray layouts made up from seeds, in no file, as a check
// that it generalises: C_reachable_true and E per layout and run, their means, the worst run
// and how many runs meet the targets (issue 3).

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "config/random_world.hpp"
#include "daemon/cli.hpp"
#include "daemon/sim_run.hpp"
#include "daemon/tools.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

constexpr const char* kPlannerBenchUsage =
    "Usage: coverd bench planner [--layouts N] [--first K] [--seeds S] [--jobs J]\n"
    "                            [--save-worlds DIR] [--json]\n"
    "\n"
    "Runs the coverage planner as 'coverd sim' does on N tray layouts made up from the seeds\n"
    "K..K+N-1 (the same layout for a seed on every machine; in no file): a 75 x 75 cm tray, 2 to\n"
    "6 axis-aligned blocks 5 to 15 cm a side, a quarter of them against a wall, at least 6.5 cm\n"
    "apart (the robot is 5.3 cm), the robot starting in the lower left corner. Each layout runs\n"
    "once with ideal sensing and with the default noise for the noise seeds 1..S. Prints each\n"
    "run's C_reachable_true (%) and E, the means of the ideal and the noisy runs (and of E in\n"
    "parts: strips, shifts, travel between zigzags and the rest, each over D_m x C; of the\n"
    "share of the distance spent travelling, of how far the planner's belief\n"
    "is off the true centre at the end, and of where the reachable floor missed lies, as\n"
    "'coverd sim' splits it), the worst run, how many runs meet the targets\n"
    "(C >= 99 % and E <= 1.12 ideal, C >= 97 % and E <= 1.25 with noise), and the collisions\n"
    "(driven into a wall or an obstacle beyond touching, as 'coverd sim' counts them) with how\n"
    "many runs had none. --save-worlds writes the layouts as world files for 'coverd sim'.\n"
    "Progress goes to stderr.";

struct Task {
  unsigned layout = 0;  // index into the layouts
  unsigned seed = 0;    // noise seed; 0: ideal sensing
  SimSummary result;
};

struct Totals {
  int runs = 0, meeting = 0, unfinished = 0;
  int collisions = 0, runs_without_collisions = 0;
  double c_sum = 0.0, e_sum = 0.0;
  double travel_share_sum = 0.0;  // of the planner's odometry distance, per run
  // E in parts: the planner's strips, shifts, travel and the rest, each over D_m x C.
  double strip_e_sum = 0.0, shift_e_sum = 0.0, travel_e_sum = 0.0, other_e_sum = 0.0;
  double belief_error_sum = 0.0;  // the planner's belief off the true centre at the end, m
  emu::MissedFloor missed_sum;    // the reachable floor missed, by where it lies, m^2
  double worst_c = 1e9;
  std::string worst;
};

void add(Totals& t, const Task& task, const std::string& name) {
  const SimSummary& s = task.result;
  const bool ideal = task.seed == 0;
  ++t.runs;
  t.c_sum += s.c_reachable_true;
  t.e_sum += s.e;
  const auto& p = s.planner;
  const double driven = p.driven_m();
  t.travel_share_sum += driven > 0.0 ? p.travel_m / driven : 0.0;
  if (const double per_e = s.d_m_m * s.c_true / 100.0; per_e > 0.0) {
    t.strip_e_sum += p.strip_m / per_e;
    t.shift_e_sum += p.shift_m / per_e;
    t.travel_e_sum += p.travel_m / per_e;
    t.other_e_sum += p.other_m / per_e;
  }
  t.belief_error_sum += s.belief_error_final_m;
  t.missed_sum += s.missed;
  if (!s.finished) ++t.unfinished;
  t.collisions += s.collisions;
  if (s.collisions == 0) ++t.runs_without_collisions;
  if (s.c_reachable_true >= (ideal ? 99.0 : 97.0) && s.e <= (ideal ? 1.12 : 1.25)) ++t.meeting;
  if (s.c_reachable_true < t.worst_c) {
    t.worst_c = s.c_reachable_true;
    t.worst = ideal ? name + " ideal" : name + " seed " + std::to_string(task.seed);
  }
}

nlohmann::json to_json(const Totals& t) {
  // With no runs (--seeds 0 leaves the noisy ones out) a mean is null, not a 0 to be misread.
  const auto mean = [&t](double sum) { return t.runs ? nlohmann::json(sum / t.runs) : nullptr; };
  const auto per_run_cm2 = [&mean](double sum_m2) { return mean(1e4 * sum_m2); };
  return {{"runs", t.runs},
          {"C_reachable_mean", mean(t.c_sum)},
          {"E_mean", mean(t.e_sum)},
          {"E_parts_mean",
           {{"strip", mean(t.strip_e_sum)},
            {"shift", mean(t.shift_e_sum)},
            {"travel", mean(t.travel_e_sum)},
            {"other", mean(t.other_e_sum)}}},
          {"travel_share_mean", mean(t.travel_share_sum)},
          {"belief_error_final_mean_m", mean(t.belief_error_sum)},
          {"missed_cm2_mean",
           {{"across_x", per_run_cm2(t.missed_sum.across_x_m2)},
            {"across_y", per_run_cm2(t.missed_sum.across_y_m2)},
            {"corner", per_run_cm2(t.missed_sum.corner_m2)},
            {"open", per_run_cm2(t.missed_sum.open_m2)}}},
          {"worst_C_reachable", t.runs ? nlohmann::json(t.worst_c) : nullptr},
          {"worst_run", t.worst},
          {"meeting_targets", t.meeting},
          {"collisions", t.collisions},
          {"runs_without_collisions", t.runs_without_collisions},
          {"unfinished", t.unfinished}};
}

void print(const char* label, const Totals& t, const char* targets) {
  if (t.runs == 0) return;
  std::printf(
      "%-5s %3d runs: C_reachable %.2f %%, E %.3f, travel %.1f %% of the distance, belief %.1f mm "
      "off at the end; worst C %.2f %% (%s); %d meet %s",
      label, t.runs, t.c_sum / t.runs, t.e_sum / t.runs, 100 * t.travel_share_sum / t.runs,
      1000 * t.belief_error_sum / t.runs, t.worst_c, t.worst.c_str(), t.meeting, targets);
  std::printf("; %d collisions, %d runs with none", t.collisions, t.runs_without_collisions);
  if (t.unfinished > 0) std::printf("; %d cut at the budget", t.unfinished);
  std::printf("\n");
  std::printf("      E in parts: strips %.3f, shifts %.3f, travel %.3f, turns and back-offs %.3f\n",
              t.strip_e_sum / t.runs, t.shift_e_sum / t.runs, t.travel_e_sum / t.runs,
              t.other_e_sum / t.runs);
  std::printf("      reachable floor missed a run: %s\n",
              describe(t.missed_sum * (1.0 / t.runs)).c_str());
}

}  // namespace

int run_planner_bench(int argc, char** argv) {
  unsigned layouts = 24, first = 1, seeds = 2;
  unsigned jobs = std::max(1U, std::thread::hardware_concurrency());
  std::string save_dir;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("layouts", po::value(&layouts)->default_value(24), "how many layouts")(
      "first", po::value(&first)->default_value(1), "the first layout's seed")(
      "seeds", po::value(&seeds)->default_value(2), "noisy runs per layout (seeds 1..S)")(
      "jobs", po::value(&jobs)->default_value(jobs), "runs at once")(
      "save-worlds", po::value(&save_dir)->value_name("DIR"), "write the layouts into DIR")(
      "json", "print the figures as one JSON object");
  po::variables_map vm;
  if (auto code = cli::parse_options("bench planner", kPlannerBenchUsage, desc, argc, argv, vm))
    return *code;
  if (layouts < 1 || layouts > 1000)
    return cli::usage_error("bench planner", "--layouts must be in 1..1000");
  if (seeds > 100) return cli::usage_error("bench planner", "--seeds must be in 0..100");
  if (jobs < 1 || jobs > 256) return cli::usage_error("bench planner", "--jobs must be in 1..256");

  std::vector<config::World> worlds;
  for (unsigned i = 0; i < layouts; ++i) worlds.push_back(config::random_tray(first + i));
  if (!save_dir.empty()) {
    try {
      fs::create_directories(save_dir);
      for (const config::World& w : worlds) {
        const fs::path path = fs::path(save_dir) / (w.name + ".json");
        std::ofstream out(path);
        out << config::world_json(w).dump(2) << '\n';
        if (!out.flush()) throw std::runtime_error("cannot write " + path.string());
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "coverd bench planner: %s\n", e.what());
      return cli::kRuntimeFailure;
    }
  }

  std::vector<Task> tasks;
  for (unsigned i = 0; i < layouts; ++i)
    for (unsigned s = 0; s <= seeds; ++s) tasks.push_back({i, s, {}});
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex progress;
  std::string failure;
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto work = [&] {
    for (std::size_t k = next++; k < tasks.size(); k = next++) {
      Task& task = tasks[k];
      SimOptions o;
      o.world = worlds[task.layout];
      o.seed = task.seed == 0 ? 1 : task.seed;
      o.model = sim_noise(task.seed == 0);
      try {
        task.result = run_simulation(o);
      } catch (const std::exception& e) {
        const std::lock_guard lock(progress);
        failure = o.world.name + ": " + e.what();
      }
      const std::lock_guard lock(progress);
      const std::size_t n = ++done;
      if (tty) {
        std::fprintf(stderr, "\rcoverd bench planner: %zu of %zu runs", n, tasks.size());
      } else if (n * 10 / tasks.size() != (n - 1) * 10 / tasks.size()) {
        std::fprintf(stderr, "coverd bench planner: %zu of %zu runs\n", n, tasks.size());
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned j = 0; j < std::min<std::size_t>(jobs, tasks.size()); ++j) pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
  if (tty) std::fprintf(stderr, "\n");
  if (!failure.empty()) {
    std::fprintf(stderr, "coverd bench planner: %s\n", failure.c_str());
    return cli::kRuntimeFailure;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Totals ideal, noisy;
  nlohmann::json per_layout = nlohmann::json::array();
  const bool json = vm.count("json") > 0;
  if (!json) {
    std::printf("%-14s %6s  %-14s", "layout", "blocks", "ideal C / E");
    for (unsigned s = 1; s <= seeds; ++s)
      std::printf("  %-14s", ("seed " + std::to_string(s) + " C / E").c_str());
    std::printf("\n");
  }
  for (unsigned i = 0; i < layouts; ++i) {
    const config::World& w = worlds[i];
    nlohmann::json runs = nlohmann::json::array();
    if (!json) std::printf("%-14s %6zu", w.name.c_str(), w.obstacles.size());
    for (unsigned s = 0; s <= seeds; ++s) {
      const Task& task = tasks[i * (seeds + 1) + s];
      add(s == 0 ? ideal : noisy, task, w.name);
      const SimSummary& r = task.result;
      runs.push_back({{"seed", s == 0 ? nlohmann::json("ideal") : nlohmann::json(s)},
                      {"C_reachable_true", r.c_reachable_true},
                      {"E", r.e},
                      {"finished", r.finished},
                      {"collisions", r.collisions},
                      {"sim_s", r.sim_s}});
      if (!json) std::printf("  %6.2f / %5.3f", r.c_reachable_true, r.e);
    }
    if (!json) std::printf("\n");
    per_layout.push_back({{"name", w.name}, {"blocks", w.obstacles.size()}, {"runs", runs}});
  }
  if (json) {
    std::cout << nlohmann::json{{"layouts", per_layout},
                                {"ideal", to_json(ideal)},
                                {"noisy", to_json(noisy)},
                                {"wall_s", wall_s}}
                     .dump()
              << '\n';
  } else {
    print("ideal", ideal, ">= 99 % and E <= 1.12");
    print("noisy", noisy, ">= 97 % and E <= 1.25");
    std::printf("%zu runs in %.1f s of wall time, %u at once\n", tasks.size(), wall_s, jobs);
  }
  return cli::kOk;
}

}  // namespace coverd::daemon
