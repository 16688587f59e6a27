coverd_test(test_planner SOURCES test_planner.cpp test_grid.cpp sim_run.cpp
            DEPS coverd_planner coverd_emulator coverd_khepera coverd_daemon)
