# demctl: the command-line client. dem_client holds everything but main, so tests can link it.
file(GLOB DEM_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM DEM_CLIENT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
if(DEM_CLIENT_SOURCES)
  add_library(dem_client STATIC ${DEM_CLIENT_SOURCES})
  target_include_directories(dem_client PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(dem_client PUBLIC dem_common dem_proto gRPC::grpc++ protobuf::libprotobuf
    OpenSSL::Crypto CLI11::CLI11 Threads::Threads)
  # `demctl plot` runs plot/dem_plot.py: copied next to the demctl executable, with the source
  # tree's copy as the last resort (client/commands.h FindPlotScript).
  target_compile_definitions(dem_client PRIVATE
    DEM_PLOT_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}/plot/dem_plot.py")
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/plot/dem_plot.py ${CMAKE_CURRENT_BINARY_DIR}/dem_plot.py
    COPYONLY)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  add_executable(demctl main.cc)
  target_link_libraries(demctl PRIVATE dem_client)
endif()
