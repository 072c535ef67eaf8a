# demctl: the command-line client. dem_client holds everything but main, so tests can link it:
# client/commands/ has one file per subcommand, client/*.cc the spec units and the output format.
file(GLOB DEM_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cc)
list(REMOVE_ITEM DEM_CLIENT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
add_library(dem_client STATIC ${DEM_CLIENT_SOURCES})
target_include_directories(dem_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem_client PUBLIC dem_common dem_proto gRPC::grpc++ protobuf::libprotobuf
  OpenSSL::Crypto CLI11::CLI11 Threads::Threads)
# `demctl plot` and `demctl compare` run plot/dem_plot.py and plot/dem_compare.py: copied next to the
# demctl executable in the build tree,
# installed to share/tumbler_dem/ (client/commands.h FindPlotScript).
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/plot/dem_plot.py ${CMAKE_CURRENT_BINARY_DIR}/dem_plot.py
  COPYONLY)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/plot/dem_compare.py
  ${CMAKE_CURRENT_BINARY_DIR}/dem_compare.py COPYONLY)
add_executable(demctl main.cc)
target_link_libraries(demctl PRIVATE dem_client dem_version)
install(TARGETS demctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The bash completion, generated from demctl's own command line after each link.
add_custom_command(TARGET demctl POST_BUILD
  COMMAND $<TARGET_FILE:demctl> completion bash > ${CMAKE_CURRENT_BINARY_DIR}/demctl.bash
  COMMENT "demctl completion bash")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/demctl.bash
  DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME demctl)
install(PROGRAMS plot/dem_plot.py plot/dem_compare.py DESTINATION ${CMAKE_INSTALL_DATADIR}/tumbler_dem)
