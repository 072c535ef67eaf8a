# dem_analysis: analyzers that read particle data and never write it (mean fields, field analysis,
# recirculation, band tracker, observables).
file(GLOB DEM_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(dem_analysis STATIC ${DEM_ANALYSIS_SOURCES})
target_link_libraries(dem_analysis PUBLIC dem_scene)
