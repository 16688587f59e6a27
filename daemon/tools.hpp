#pragma once
// The coverd subcommands, each a function of (argc, argv) after the subcommand's own words,
// returning the exit code.

namespace coverd::daemon {

int run_drive(int argc, char** argv);
int run_bench(int argc, char** argv);
int run_metrics(int argc, char** argv);
int run_sim(int argc, char** argv);
int run_measure(int argc, char** argv);
int run_camera_bench(int argc, char** argv);   // coverd bench camera
int run_planner_bench(int argc, char** argv);  // coverd bench planner

}  // namespace coverd::daemon
