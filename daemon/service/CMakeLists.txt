# coverd daemon: the service's wiring, control socket, run loop, records and systemd protocols.
coverd_library(coverd_service
  SOURCES json_rpc.cpp base64.cpp peer_access.cpp control_server.cpp records.cpp
          coverage_feed.cpp camera_feed.cpp run_loop.cpp notify.cpp service.cpp service_methods.cpp daemon_tool.cpp
          demo_tool.cpp
  DEPS coverd_daemon coverd_emulator_pty coverd_khepera coverd_planner coverd_metrics
       nlohmann_json::nlohmann_json spdlog::spdlog Boost::program_options)
# COVERD_UNITY: demo_tool.cpp and daemon_tool.cpp each have a file-local kUsage.
set_source_files_properties(demo_tool.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# The camera thread (camera_feed.cpp) and coverd demo; kept out of the interface.
target_link_libraries(coverd_service PRIVATE coverd_camera opencv_core opencv_imgproc)

coverd_program(coverctl SOURCES ../coverctl_main.cpp DEPS coverd_service)
