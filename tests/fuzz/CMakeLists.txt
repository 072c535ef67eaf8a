# libFuzzer targets (DEM_FUZZ=ON, clang; scripts/fuzz builds and runs them in build-fuzz/), one .cc
# each; tests/fuzz/corpus/<target>/ holds their seeds. make_checkpoint_seeds writes checkpoint
# seeds from real runs of the fuzz jobs.
foreach(target spec_fuzz units_fuzz checkpoint_fuzz)
  add_executable(${target} ${target}.cc)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(spec_fuzz PRIVATE dem_server)
target_link_libraries(units_fuzz PRIVATE dem_client)
target_sources(checkpoint_fuzz PRIVATE hdf5_model.cc)
target_link_libraries(checkpoint_fuzz PRIVATE dem_server)
add_executable(make_checkpoint_seeds make_checkpoint_seeds.cc)
target_link_libraries(make_checkpoint_seeds PRIVATE dem_server)
