coverd_library(coverd_daemon
  SOURCES cli.cpp robot_device.cpp drive_tool.cpp bench_tool.cpp metrics_tool.cpp sim_run.cpp sim_tool.cpp
          sim_map.cpp measure_tool.cpp camera_bench_tool.cpp planner_bench_tool.cpp
  DEPS coverd_config coverd_khepera coverd_emulator_pty coverd_metrics coverd_planner Boost::program_options)
# Only sim_map.cpp draws (coverd sim's map.png); OpenCV stays out of coverd_daemon's interface.
target_link_libraries(coverd_daemon PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
# measure and bench camera: the camera pipeline, also kept out of the interface.
target_link_libraries(coverd_daemon PRIVATE coverd_camera)

# The service (coverd daemon) and coverctl.
add_subdirectory(service)

coverd_program(coverd SOURCES main.cpp DEPS coverd_daemon coverd_service)
