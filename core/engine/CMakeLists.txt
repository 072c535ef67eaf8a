# dem_engine: the time-stepping machine (particles, contact law, walls, neighbour list, pair loop,
# integrator, World). Eigen and OpenMP only.
file(GLOB DEM_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(dem_engine STATIC ${DEM_ENGINE_SOURCES})
target_include_directories(dem_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem_engine PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX Threads::Threads)
