// coverd metrics: equations (8) and (9) of the seed paper on given figures.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "daemon/cli.hpp"
#include "daemon/tools.hpp"
#include "metrics/equations.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;

constexpr const char* kMetricsUsage =
    "Usage: coverd metrics --at PX --ao PX --ar PX --da M --floor-area M2 [--robot-width M] "
    "[--json]\n"
    "\n"
    "Computes the paper's metrics from given figures: coverage C = 100 A_r / (A_t - A_o)\n"
    "(equation 8, in percent), the idealised minimum path D_m = floor area / robot width, and\n"
    "efficiency E = D_a / (D_m x C) (equation 9, with C as a fraction). The paper's section 6:\n"
    "  coverd metrics --at 171008 --ao 20000 --ar 118586 --da 6.00 --floor-area 0.3116";

}  // namespace

int run_metrics(int argc, char** argv) {
  double at = 0, ao = 0, ar = 0, da = 0, floor_m2 = 0, width_m = 0.053;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("at", po::value(&at)->required()->value_name("PX"),
                     "A_t: the tray's area (pixels of the deskewed map, or any unit)")(
      "ao", po::value(&ao)->required()->value_name("PX"), "A_o: the obstacles' area, same unit")(
      "ar", po::value(&ar)->required()->value_name("PX"), "A_r: the area the robot covered")(
      "da", po::value(&da)->required()->value_name("M"), "D_a: distance travelled, metres")(
      "floor-area", po::value(&floor_m2)->required()->value_name("M2"),
      "the floor's area in square metres (tray minus obstacles)")(
      "robot-width", po::value(&width_m)->default_value(0.053, "0.053")->value_name("M"),
      "the robot's width, metres")("json", "print {\"C\": .., \"D_m\": .., \"E\": ..}");
  po::variables_map vm;
  if (auto code = cli::parse_options("metrics", kMetricsUsage, desc, argc, argv, vm)) return *code;
  const auto bad = [](const std::string& what) { return cli::usage_error("metrics", what); };
  // Finite first: infinity passes every comparison below and gave "C = nan %".
  for (const auto& [name, v] : {std::pair<const char*, double>{"--at", at},
                                {"--ao", ao},
                                {"--ar", ar},
                                {"--da", da},
                                {"--floor-area", floor_m2},
                                {"--robot-width", width_m}})
    if (!std::isfinite(v)) return bad(std::string(name) + " must be a finite number");
  if (!(at > 0)) return bad("--at must be > 0");
  if (!(ao >= 0 && ao < at)) return bad("--ao must be >= 0 and less than --at");
  if (!(ar >= 0 && ar <= at - ao)) return bad("--ar must be >= 0 and at most --at minus --ao");
  if (!(da >= 0)) return bad("--da must be >= 0");
  if (!(floor_m2 > 0)) return bad("--floor-area must be > 0");
  if (!(width_m > 0)) return bad("--robot-width must be > 0");

  const double c = metrics::coverage_percent(at, ao, ar);
  const double dm = metrics::minimum_path_m(floor_m2, width_m);
  const double e = metrics::efficiency(da, dm, c);
  if (vm.count("json")) {
    // E is undefined when nothing was covered: null rather than a number.
    nlohmann::json j{{"C", c}, {"D_m", dm}, {"E", nullptr}};
    if (!std::isnan(e)) j["E"] = e;
    std::cout << j.dump() << '\n';
    return cli::kOk;
  }
  std::printf("C   = %.2f %%  (equation 8: 100 x %g / (%g - %g))\n", c, ar, at, ao);
  std::printf("D_m = %.3f m  (%g m^2 / %g m)\n", dm, floor_m2, width_m);
  if (std::isnan(e))
    std::printf("E   = undefined (nothing covered)\n");
  else
    std::printf("E   = %.3f    (equation 9: %g / (%.3f x %.4f))\n", e, da, dm, c / 100.0);
  return cli::kOk;
}

}  // namespace coverd::daemon
