# The paper's tray, built in: generated from worlds/paper-tray.json.
file(READ ${PROJECT_SOURCE_DIR}/worlds/paper-tray.json PAPER_TRAY_JSON)
configure_file(builtin_world.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_world.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/worlds/paper-tray.json)

coverd_library(coverd_config
  SOURCES world.cpp files.cpp random_world.cpp config.cpp json_reader.cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_world.cpp
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json)
