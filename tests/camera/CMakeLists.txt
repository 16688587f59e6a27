coverd_test(test_camera
  SOURCES test_homography.cpp test_coverage_map.cpp test_accuracy.cpp test_sources.cpp
          test_camera_config.cpp
  DEPS coverd_camera coverd_config coverd_metrics nlohmann_json::nlohmann_json opencv_videoio)

# The test videos' maker, for the measure tests and the camera benchmarks (not installed).
add_executable(render-test-video render_video.cpp)
target_link_libraries(render-test-video PRIVATE coverd_camera coverd_config coverd_metrics
                                                Boost::program_options nlohmann_json::nlohmann_json
                                                opencv_videoio opencv_imgcodecs coverd_options)
set_target_properties(render-test-video PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# coverd measure and coverd bench camera, run as programs.
coverd_test(test_camera_tools SINGLE_THREADED
  SOURCES test_tools.cpp
  DEPS coverd_camera coverd_config nlohmann_json::nlohmann_json opencv_videoio opencv_imgcodecs)
target_include_directories(test_camera_tools PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(test_camera_tools coverd render-test-video)
