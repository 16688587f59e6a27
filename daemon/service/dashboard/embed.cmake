# Writes OUT, a C++ file defining coverd::daemon::dashboard_page() as the bytes of IN (the
# dashboard page), so that the daemon serves it with no file to find at run time.
file(READ "${IN}" page)
string(FIND "${page}" ")coverd_page\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${IN} contains the raw string's delimiter )coverd_page\"")
endif()
file(WRITE "${OUT}.tmp"
  "// Generated from daemon/service/dashboard/index.html by embed.cmake; do not edit.\n"
  "#include \"daemon/service/http_server.hpp\"\n\n"
  "namespace coverd::daemon {\n\n"
  "std::string_view dashboard_page() {\n"
  "  static constexpr char kPage[] = R\"coverd_page(${page})coverd_page\";\n"
  "  return {kPage, sizeof kPage - 1};\n"
  "}\n\n"
  "}  // namespace coverd::daemon\n")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUT}.tmp")
