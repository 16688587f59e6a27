coverd_library(coverd_metrics
  SOURCES equations.cpp coverage_grid.cpp reachable.cpp
  DEPS Eigen3::Eigen)
