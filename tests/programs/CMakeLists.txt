coverd_test(test_programs
  SOURCES khepera_emu_test.cpp coverd_tools_test.cpp
  DEPS coverd_khepera coverd_daemon nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
target_include_directories(test_programs PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(test_programs khepera-emu coverd)
