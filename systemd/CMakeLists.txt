# systemd units, sysusers.d, tmpfiles.d and modules-load.d entries and the example
# configuration, installed by cmake --install (--prefix and DESTDIR both work). The units name
# /usr/bin/coverd, /etc/coverd/coverd.json and /usr/share/doc/coverd; installed elsewhere, they
# name those places.
include(GNUInstallDirs)
set(COVERD_SYSTEMD_UNITDIR "lib/systemd/system" CACHE STRING
    "where coverd.service and coverd.socket go, relative to the install prefix")

# At install time, from the prefix then given (cmake --install --prefix P): GNUInstallDirs' rule
# for the configuration, /etc for /usr and P/etc otherwise.
install(CODE "
  if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
    set(_coverd_etc \"/etc/coverd\")
  else()
    set(_coverd_etc \"\${CMAKE_INSTALL_PREFIX}/etc/coverd\")
  endif()
  foreach(_unit coverd.service coverd.socket)
    file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/\${_unit}\" _text)
    string(REPLACE \"/usr/bin/coverd\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/coverd\"
           _text \"\${_text}\")
    string(REPLACE \"/etc/coverd/coverd.json\" \"\${_coverd_etc}/coverd.json\" _text \"\${_text}\")
    string(REPLACE \"/usr/share/doc/coverd\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DOCDIR}\"
           _text \"\${_text}\")
    file(WRITE \"${CMAKE_CURRENT_BINARY_DIR}/install/\${_unit}\" \"\${_text}\")
  endforeach()
  file(INSTALL DESTINATION \"\${_coverd_etc}\" TYPE FILE FILES \"${CMAKE_CURRENT_SOURCE_DIR}/coverd.json\")
")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/install/coverd.service
              ${CMAKE_CURRENT_BINARY_DIR}/install/coverd.socket
        DESTINATION ${COVERD_SYSTEMD_UNITDIR})
install(FILES coverd.sysusers DESTINATION lib/sysusers.d RENAME coverd.conf)
install(FILES coverd.tmpfiles DESTINATION lib/tmpfiles.d RENAME coverd.conf)
install(FILES coverd.modules DESTINATION lib/modules-load.d RENAME coverd.conf)
install(FILES coverd.json coverd-http.conf DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
