coverd_test(test_planner SINGLE_THREADED SOURCES test_planner.cpp test_floor_map.cpp test_layouts.cpp test_angle.cpp
            DEPS coverd_planner coverd_emulator coverd_khepera coverd_daemon)
target_include_directories(test_planner PRIVATE ${PROJECT_SOURCE_DIR}/tests)
