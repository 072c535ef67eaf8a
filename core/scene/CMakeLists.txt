# dem_scene: what builds a World from a job: the configuration, bed placement, rough-wall
# generation, fidelity presets and the stability region.
file(GLOB DEM_SCENE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(dem_scene STATIC ${DEM_SCENE_SOURCES})
target_link_libraries(dem_scene PUBLIC dem_engine dem_status)
