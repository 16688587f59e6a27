coverd_library(coverd_metrics
  SOURCES equations.cpp coverage_grid.cpp reachable.cpp
  DEPS Eigen3::Eigen)
# Not a unity build (COVERD_UNITY): coverage_grid.cpp and reachable.cpp each have a file-local kInf.
set_target_properties(coverd_metrics PROPERTIES UNITY_BUILD OFF)
