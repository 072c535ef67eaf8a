# The systemd unit, with the installed path of demd filled in at install time, so that
# `cmake --install build --prefix P` writes P/bin/demd into it whatever prefix was configured.
set(DEM_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING
    "where `cmake --install` puts demd.service (a relative path is under the prefix)")
install(CODE "
  set(DEMD_INSTALLED_PATH \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/demd\")
  configure_file(\"${CMAKE_CURRENT_SOURCE_DIR}/demd.service.in\"
                 \"${CMAKE_CURRENT_BINARY_DIR}/demd.service\" @ONLY)
")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/demd.service DESTINATION ${DEM_SYSTEMD_UNIT_DIR})
# demd-health: the gRPC health probe of the container HEALTHCHECK (health/demd-health.cc).
add_executable(demd-health health/demd-health.cc)
target_link_libraries(demd-health PRIVATE gRPC::grpc++)
install(TARGETS demd-health RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
