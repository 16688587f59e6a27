coverd_library(coverd_config
  SOURCES world.cpp config.cpp
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json)
