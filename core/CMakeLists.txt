# dem_core: the physics engine. Includes neither gRPC nor HDF5.
file(GLOB DEM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(dem_core STATIC ${DEM_CORE_SOURCES})
target_include_directories(dem_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem_core PUBLIC Eigen3::Eigen spdlog::spdlog OpenMP::OpenMP_CXX Threads::Threads)
