# Install rules and the Debian package ("an install target (and a CPack .deb)
# puts the binary, the unit and /etc/hatchd/hatchd.yaml in place"; docs/deployment.md "Install").
#
#   cmake --install build --prefix /usr/local     # or any staging prefix
#   (cd build && cpack -G DEB)                   # hatchd_<version>_<arch>.deb, prefix /usr
#
# Layout under the prefix: bin/ (hatchd, hatchctl, hatch-sim, hatch-eval), lib/systemd/system/
# (hatchd.service and the template hatchd@.service for several sensors, their ExecStart naming
# <prefix>/bin/hatchd), lib/modules-load.d/hatchd.conf, share/hatchd/web/ (the page,
# src/daemon/web/CMakeLists.txt), share/doc/hatchd/. The config goes to /etc/hatchd/hatchd.yaml
# when the prefix is /usr (the .deb; there it is a conffile), else to
# <prefix>/etc/hatchd/hatchd.yaml, so that a staging install never writes to the machine's /etc.
include_guard(GLOBAL)
include(GNUInstallDirs)

# hatchd and hatchctl install themselves (src/daemon, tools/hatchctl); the other tools do not.
install(TARGETS hatch-sim hatch-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The units and the config depend on the prefix chosen at *install* time (cmake --install
# --prefix, or CPack's /usr), so they are written by install code, not at configure time.
# file(INSTALL) honours DESTDIR, which is how CPack stages the package. Both units get the same
# rewriting: ExecStart's binary, and the config's folder (/etc/hatchd/hatchd.yaml for the single
# unit, /etc/hatchd/%i.yaml for the template) under the prefix unless it is /usr. The template
# is installed, never enabled: an instance is enabled by name (docs/deployment.md).
set(_hatch_unit_dir ${PROJECT_SOURCE_DIR}/systemd)
set(_hatch_config_src ${PROJECT_SOURCE_DIR}/config/hatchd.yaml)
set(_hatch_stage ${PROJECT_BINARY_DIR}/hatch-install)
install(CODE "
    set(_bindir \"${CMAKE_INSTALL_BINDIR}\")
    if(NOT IS_ABSOLUTE \"\${_bindir}\")
        set(_bindir \"\${CMAKE_INSTALL_PREFIX}/\${_bindir}\")
    endif()
    foreach(_name hatchd.service hatchd@.service)
        file(READ \"${_hatch_unit_dir}/\${_name}\" _unit)
        string(REPLACE \"ExecStart=/usr/bin/hatchd \" \"ExecStart=\${_bindir}/hatchd \" _unit \"\${_unit}\")
        if(NOT CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
            string(REPLACE \"/etc/hatchd/\" \"\${CMAKE_INSTALL_PREFIX}/etc/hatchd/\" _unit \"\${_unit}\")
        endif()
        file(WRITE \"${_hatch_stage}/\${_name}\" \"\${_unit}\")
        file(INSTALL \"${_hatch_stage}/\${_name}\"
             DESTINATION \"\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\"
             PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
    endforeach()

    if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
        set(_etc /etc)
    else()
        set(_etc \"\${CMAKE_INSTALL_PREFIX}/etc\")
    endif()
    # Root-only: the file may hold server.control_token. The service gets it as a credential.
    file(INSTALL \"${_hatch_config_src}\" DESTINATION \"\${_etc}/hatchd\"
         PERMISSIONS OWNER_READ OWNER_WRITE)
")
install(FILES ${PROJECT_SOURCE_DIR}/systemd/modules-load.d/hatchd.conf
        DESTINATION lib/modules-load.d)
# The docs, and the documented default config as an example to compare a site's file against.
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/config/hatchd.yaml DESTINATION ${CMAKE_INSTALL_DOCDIR}
        RENAME hatchd.yaml.example)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}
        FILES_MATCHING PATTERN "*.md" PATTERN "*.png" PATTERN "*.svg")
# The JSON socket's contract as JSON Schemas (requests, replies, the cycle object), for a PLC
# gateway's own tests; and the Modbus gateway example of docs/plc.md.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/json-schema/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/json-schema
        FILES_MATCHING PATTERN "*.schema.json")
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/hatchctl/plc-gateway.py
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
# The JSON socket's protocol (every request, reply and error code) beside the schemas.
install(FILES ${PROJECT_SOURCE_DIR}/tools/hatchctl/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}
        RENAME json-protocol.md)

# ---------------------------------------------------------------- the .deb (CPack)
set(HATCH_PACKAGE_MAINTAINER "hatchd maintainers <hatchd@example.invalid>"
    CACHE STRING "Maintainer field of the .deb")
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME hatchd)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_CONTACT "${HATCH_PACKAGE_MAINTAINER}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES TRUE)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${HATCH_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# The summary above is the first line; CPack indents these continuation lines itself.
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "hatchd finds the four corners of a ship's or rail car's hatch once per crane cycle from a
Quanergy M8 LiDAR on a Modbus pan-tilt unit, and serves them to the crane's PLC gateway as
newline-delimited JSON over TCP. Ships the systemd unit (not enabled: edit
/etc/hatchd/hatchd.yaml for the site first), a template unit for several sensors on one PC
(hatchd@NAME, config /etc/hatchd/NAME.yaml, never enabled by the package), the commissioning
page, hatchctl, hatch-sim and hatch-eval.")
# Library dependencies from the binaries themselves (dpkg-shlibdeps, in dpkg-dev).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Maintainer scripts: reload systemd, never enable or start on first install (the site config
# must be edited first); restart on upgrade only if it was running; stop on removal.
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/systemd/debian/conffiles
    ${PROJECT_SOURCE_DIR}/systemd/debian/postinst
    ${PROJECT_SOURCE_DIR}/systemd/debian/prerm
    ${PROJECT_SOURCE_DIR}/systemd/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
include(CPack)
