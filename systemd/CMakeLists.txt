# systemd units, sysusers.d and tmpfiles.d entries and the example configuration, installed by
# cmake --install (every destination relative to the install prefix, so --prefix and DESTDIR
# both work). The unit names /usr/bin/coverd; installed elsewhere, it names that place.
include(GNUInstallDirs)
set(COVERD_SYSTEMD_UNITDIR "lib/systemd/system" CACHE STRING
    "where coverd.service and coverd.socket go, relative to the install prefix")

install(CODE "
  file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/coverd.service\" _unit)
  string(REPLACE \"/usr/bin/coverd\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/coverd\"
         _unit \"\${_unit}\")
  file(WRITE \"${CMAKE_CURRENT_BINARY_DIR}/install/coverd.service\" \"\${_unit}\")
")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/install/coverd.service coverd.socket
        DESTINATION ${COVERD_SYSTEMD_UNITDIR})
install(FILES coverd.sysusers DESTINATION lib/sysusers.d RENAME coverd.conf)
install(FILES coverd.tmpfiles DESTINATION lib/tmpfiles.d RENAME coverd.conf)
install(FILES coverd.json DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/coverd)
install(FILES coverd.json coverd-http.conf DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
