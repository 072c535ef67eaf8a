# dem_server: spec validation, job store, job queue, service handler, result writer (everything of
# demd but main). demd: the daemon and its `run` foreground mode.
file(GLOB DEM_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/slurm/*.cc)
list(REMOVE_ITEM DEM_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
add_library(dem_server STATIC ${DEM_SERVER_SOURCES})
target_include_directories(dem_server PUBLIC ${PROJECT_SOURCE_DIR} ${HDF5_C_INCLUDE_DIRS})
target_link_libraries(dem_server PUBLIC dem_run dem_common dem_version dem_proto gRPC::grpc++
  gRPC::grpc++_reflection protobuf::libprotobuf spdlog::spdlog SQLite::SQLite3 OpenSSL::Crypto
  ${HDF5_C_LIBRARIES} ${HDF5_C_HL_LIBRARIES} ${HDF5_HL_LIBRARIES} Threads::Threads)
add_executable(demd main.cc)
target_link_libraries(demd PRIVATE dem_server dem_version CLI11::CLI11)
install(TARGETS demd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
