# systemd units, sysusers.d, tmpfiles.d and modules-load.d entries and the example
# configuration, installed by cmake --install (--prefix and DESTDIR both work). The units name
# /usr/bin/coverd, /etc/coverd/coverd.json and /usr/share/doc/coverd; installed elsewhere, they
# name those places.
include(GNUInstallDirs)
set(COVERD_SYSTEMD_UNITDIR "lib/systemd/system" CACHE STRING
    "where coverd.service and coverd.socket go, relative to the install prefix")

# At install time, from the prefix then given (cmake --install --prefix P), GNUInstallDirs'
# rule for the configuration: CMAKE_INSTALL_SYSCONFDIR if absolute, /etc for / and /usr,
# /etc/opt/... for /opt/..., else P/etc.
install(CODE "
  set(_coverd_sysconf \"${CMAKE_INSTALL_SYSCONFDIR}\")
  if(IS_ABSOLUTE \"\${_coverd_sysconf}\")
    set(_coverd_etc \"\${_coverd_sysconf}/coverd\")
  elseif(CMAKE_INSTALL_PREFIX STREQUAL \"/\" OR CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
    set(_coverd_etc \"/\${_coverd_sysconf}/coverd\")
  elseif(CMAKE_INSTALL_PREFIX MATCHES \"^/opt/\")
    set(_coverd_etc \"/\${_coverd_sysconf}\${CMAKE_INSTALL_PREFIX}/coverd\")
  else()
    set(_coverd_etc \"\${CMAKE_INSTALL_PREFIX}/\${_coverd_sysconf}/coverd\")
  endif()
  foreach(_unit coverd.service coverd.socket)
    file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/\${_unit}\" _text)
    string(REPLACE \"/usr/bin/coverd\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/coverd\"
           _text \"\${_text}\")
    string(REPLACE \"/etc/coverd/coverd.json\" \"\${_coverd_etc}/coverd.json\" _text \"\${_text}\")
    string(REPLACE \"/usr/share/doc/coverd\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DOCDIR}\"
           _text \"\${_text}\")
    # Through a temporary folder, not the build tree, which a sudo cmake --install would
    # leave root's.
    string(RANDOM LENGTH 8 _coverd_tag)
    set(_coverd_tmp \"/tmp/coverd-units-\${_coverd_tag}\")
    file(WRITE \"\${_coverd_tmp}/\${_unit}\" \"\${_text}\")
    file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/${COVERD_SYSTEMD_UNITDIR}\" TYPE FILE
         FILES \"\${_coverd_tmp}/\${_unit}\")
    file(REMOVE_RECURSE \"\${_coverd_tmp}\")
  endforeach()
  # The tmpfiles.d entry names the configuration too (its mode).
  file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/coverd.tmpfiles\" _text)
  string(REPLACE \"/etc/coverd/coverd.json\" \"\${_coverd_etc}/coverd.json\" _text \"\${_text}\")
  string(RANDOM LENGTH 8 _coverd_tag)
  set(_coverd_tmp \"/tmp/coverd-units-\${_coverd_tag}\")
  file(WRITE \"\${_coverd_tmp}/coverd.conf\" \"\${_text}\")
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/lib/tmpfiles.d\" TYPE FILE
       FILES \"\${_coverd_tmp}/coverd.conf\")
  file(REMOVE_RECURSE \"\${_coverd_tmp}\")
  # The configuration is the lab's once installed: an update leaves it (the example is in the
  # docs' examples, to compare with).
  if(EXISTS \"\$ENV{DESTDIR}\${_coverd_etc}/coverd.json\")
    message(STATUS \"Kept: \$ENV{DESTDIR}\${_coverd_etc}/coverd.json (installed before; the new example is \"
                   \"${CMAKE_INSTALL_DOCDIR}/examples/coverd.json)\")
  else()
    file(INSTALL DESTINATION \"\${_coverd_etc}\" TYPE FILE FILES \"${CMAKE_CURRENT_SOURCE_DIR}/coverd.json\")
  endif()
")
install(FILES coverd.sysusers DESTINATION lib/sysusers.d RENAME coverd.conf)
install(FILES coverd.modules DESTINATION lib/modules-load.d RENAME coverd.conf)
install(FILES coverd.json coverd-http.conf DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
