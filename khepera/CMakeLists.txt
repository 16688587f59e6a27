coverd_library(coverd_khepera
  SOURCES codec.cpp link_errors.cpp serial_link.cpp driver.cpp odometry.cpp moves.cpp
  DEPS coverd_config Boost::headers Eigen3::Eigen Threads::Threads)
