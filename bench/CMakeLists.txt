# Benchmarks are scripts (bench/*.sh, bench/*.py) driving demd run, plus small programs timing one
# component of core/.
add_executable(dem_wallgen_bench wallgen_bench.cc)
target_link_libraries(dem_wallgen_bench PRIVATE dem_scene)
add_executable(dem_step_bench step_bench.cc)
target_link_libraries(dem_step_bench PRIVATE dem_scene)
