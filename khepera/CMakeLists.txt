coverd_library(coverd_khepera
  SOURCES codec.cpp
  DEPS coverd_config)
