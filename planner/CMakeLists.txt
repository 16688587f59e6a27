coverd_library(coverd_planner SOURCES planner.cpp motion.cpp snapshot.cpp strip_grid.cpp
               DEPS Eigen3::Eigen)
