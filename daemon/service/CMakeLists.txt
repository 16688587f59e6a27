# coverd daemon: the service's wiring, control socket, run loop, records and systemd protocols.
coverd_library(coverd_service
  SOURCES json_rpc.cpp base64.cpp peer_access.cpp control_server.cpp records.cpp
          coverage_feed.cpp camera_feed.cpp run_loop.cpp notify.cpp service.cpp service_methods.cpp daemon_tool.cpp
          demo_tool.cpp http_server.cpp prometheus.cpp ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp
  DEPS coverd_daemon coverd_emulator_pty coverd_khepera coverd_planner coverd_metrics
       nlohmann_json::nlohmann_json spdlog::spdlog Boost::program_options)
# The dashboard page, compiled in: the daemon serves it with no file to find at run time.
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/dashboard/index.html
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/embed.cmake
  DEPENDS dashboard/index.html dashboard/embed.cmake
  COMMENT "Embedding the dashboard page")
# The camera thread (camera_feed.cpp) and coverd demo; kept out of the interface.
target_link_libraries(coverd_service PRIVATE coverd_camera opencv_core opencv_imgproc)

coverd_program(coverctl SOURCES ../coverctl_main.cpp DEPS coverd_service)
