coverd_test(test_daemon_units
  SOURCES test_service_units.cpp test_control_server.cpp test_run_loop.cpp test_camera_feed.cpp
          test_http_units.cpp
  DEPS coverd_service opencv_core)
target_include_directories(test_daemon_units PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# coverd daemon, khepera-emu and coverctl as separate processes.
coverd_test(test_daemon_programs
  SOURCES test_daemon_runs.cpp test_daemon_socket.cpp test_systemd_units.cpp test_demo_camera.cpp
          test_http.cpp
  DEPS nlohmann_json::nlohmann_json)
target_include_directories(test_daemon_programs PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(test_daemon_programs coverd coverctl khepera-emu)

# Hostile input, limits and access (issue 6) against coverd daemon; the JSON-RPC fuzz corpus.
coverd_test(test_daemon_hostile
  SOURCES test_hostile_input.cpp test_access.cpp
  DEPS nlohmann_json::nlohmann_json)
target_include_directories(test_daemon_hostile PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(test_daemon_hostile coverd)
coverd_test(test_jsonrpc_corpus SINGLE_THREADED
  SOURCES test_jsonrpc_corpus.cpp ${PROJECT_SOURCE_DIR}/tests/fuzz/jsonrpc_fuzz_body.cpp
  DEPS coverd_service)
target_include_directories(test_jsonrpc_corpus PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)

# Faults and load (issue 6): the daemon killed, its records unwritable, many clients.
coverd_test(test_daemon_faults
  SOURCES test_process_faults.cpp test_records_faults.cpp test_load.cpp
  DEPS coverd_service opencv_core opencv_imgcodecs)
target_include_directories(test_daemon_faults PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(test_daemon_faults coverd khepera-emu)

# Serial and camera faults (issue 6) against coverd daemon and khepera-emu --fault.
coverd_test(test_daemon_link_faults
  SOURCES test_serial_faults.cpp test_camera_faults.cpp
  DEPS nlohmann_json::nlohmann_json)
target_include_directories(test_daemon_link_faults PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(test_daemon_link_faults coverd khepera-emu render-test-video)

# The dashboard in headless Chromium (issue 7), and what HTTP clients cost the control loop.
coverd_test(test_dashboard UNSANITIZED
  SOURCES test_dashboard.cpp test_http_load.cpp
  DEPS coverd_service opencv_core opencv_imgcodecs)
target_include_directories(test_dashboard PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(test_dashboard coverd coverctl)
