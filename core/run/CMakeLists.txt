# dem_run: the run protocol (place, settle, warm up, sample, finish), the stability guard and the
# collision probe. What demd's workers and `demd run` call.
file(GLOB DEM_RUN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(dem_run STATIC ${DEM_RUN_SOURCES})
target_link_libraries(dem_run PUBLIC dem_analysis dem_scene dem_engine dem_status
  PRIVATE spdlog::spdlog)
