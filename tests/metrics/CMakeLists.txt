coverd_test(test_metrics SINGLE_THREADED
  SOURCES test_equations.cpp test_coverage_grid.cpp test_reachable.cpp
  DEPS coverd_metrics)
