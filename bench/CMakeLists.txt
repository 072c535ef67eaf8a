# Benchmarks are scripts (bench/*.sh, bench/*.py) driving demd run, plus small programs timing one
# component of core/.
add_executable(dem_wallgen_bench wallgen_bench.cc)
target_link_libraries(dem_wallgen_bench PRIVATE dem_scene)
add_executable(dem_step_bench step_bench.cc)
target_link_libraries(dem_step_bench PRIVATE dem_scene)
# The job memory estimate against a run's peak resident set (bench/memory_estimate.sh); it builds
# the SimConfig as demd does, so it needs the server library.
if(TARGET dem_server)
  add_executable(dem_memory_bench memory_bench.cc)
  target_link_libraries(dem_memory_bench PRIVATE dem_server)
endif()
# The /summary observables recomputed from a file's /fields (bench/surface_speed_seeds.sh).
add_executable(dem_fields_observables fields_observables.cc)
target_include_directories(dem_fields_observables PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_link_libraries(dem_fields_observables PRIVATE dem_analysis ${HDF5_C_LIBRARIES})
