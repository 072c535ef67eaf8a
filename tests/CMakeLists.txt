include(GoogleTest)
# Physics and engine tests: tests/core/*.cc
file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cc)
if(CORE_TEST_SOURCES)
  add_executable(dem_core_tests ${CORE_TEST_SOURCES})
  target_link_libraries(dem_core_tests PRIVATE dem_run GTest::gtest_main)
  gtest_discover_tests(dem_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
# Service tests (validation, store, queue, handler, end to end): tests/server/*.cc
file(GLOB SERVER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*.cc)
if(SERVER_TEST_SOURCES AND TARGET dem_server AND TARGET demd AND TARGET demctl)
  add_executable(dem_server_tests ${SERVER_TEST_SOURCES})
  # dem_client for the plot test: it asks demctl's own code which interpreter `demctl plot` runs.
  target_link_libraries(dem_server_tests PRIVATE dem_server dem_client GTest::gtest_main)
  target_compile_definitions(dem_server_tests PRIVATE
    DEMD_PATH="$<TARGET_FILE:demd>" DEMCTL_PATH="$<TARGET_FILE:demctl>")
  add_dependencies(dem_server_tests demd demctl)
  gtest_discover_tests(dem_server_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
# The result file as xarray (h5netcdf) and h5py open it, on a real `demd run` (pytest; skipped,
# exit 77, where the interpreter lacks pytest, xarray or h5netcdf). Debian's python3 has them
# (scripts/install-deps); a python3 first on PATH (pyenv) may not.
if(TARGET demd)
  find_program(DEM_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT DEM_TEST_PYTHON)
    find_program(DEM_TEST_PYTHON NAMES python3)
  endif()
  add_test(NAME result_file_xarray COMMAND ${DEM_TEST_PYTHON}
    ${CMAKE_CURRENT_SOURCE_DIR}/server/result_file_test.py $<TARGET_FILE:demd>)
  set_tests_properties(result_file_xarray PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
# Client tests (unit parsing, formatting): tests/client/*.cc
file(GLOB CLIENT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/client/*.cc)
if(CLIENT_TEST_SOURCES AND TARGET dem_client)
  add_executable(dem_client_tests ${CLIENT_TEST_SOURCES})
  target_link_libraries(dem_client_tests PRIVATE dem_client GTest::gtest_main)
  gtest_discover_tests(dem_client_tests DISCOVERY_TIMEOUT 60)
endif()
# ThreadSanitizer's suites (scripts/test-sanitizers tsan): the pair loop, the step's thread team
# and flag waits, the neighbour and rough-wall lists and the job queue, in one executable of their own so that the tsan build
# compiles only them (prefixed "threaded." beside the same tests of the other executables).
if(DEM_SANITIZE MATCHES "thread" AND TARGET dem_server)
  add_executable(dem_threaded_tests EXCLUDE_FROM_ALL core/pair_force_test.cc
    core/thread_team_test.cc core/flag_wait_test.cc core/neighbor_list_test.cc
    core/determinism_test.cc server/job_queue_test.cc)
  target_link_libraries(dem_threaded_tests PRIVATE dem_server GTest::gtest_main)
  gtest_discover_tests(dem_threaded_tests TEST_PREFIX threaded. DISCOVERY_TIMEOUT 120
    PROPERTIES TIMEOUT 1800)
endif()
# The #include lines against the one-way layering of core/ (scripts/check-layering).
add_test(NAME layering COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layering ${PROJECT_SOURCE_DIR})
# `cmake --install` into a fresh prefix; the installed demd and demctl (plot included) alone.
add_test(NAME install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(install PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# demd --backend slurm against a one-node Slurm that the script starts in a temp dir (root only;
# skipped elsewhere): array, watch, cancel, restart, fetch and a time-limit resume.
if(TARGET demd AND TARGET demd-health)
  # The container's health probe against a real demd: SERVING, then unreachable once it stopped.
  add_test(NAME health_probe COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/health_probe_test.sh
    $<TARGET_FILE:demd> $<TARGET_FILE:demd-health>)
  set_tests_properties(health_probe PROPERTIES TIMEOUT 120)
endif()
if(TARGET demd AND TARGET demctl)
  add_test(NAME slurm_backend COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_backend_test.sh
    $<TARGET_FILE:demd> $<TARGET_FILE:demctl>)
  set_tests_properties(slurm_backend PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS slurm)
endif()
