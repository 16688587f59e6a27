coverd_library(coverd_planner SOURCES planner.cpp motion.cpp snapshot.cpp floor_map.cpp heading.cpp
               DEPS Eigen3::Eigen)
