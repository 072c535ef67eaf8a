# tumbler_dem, the Python client (clients/python/README.md). Its own setup.py (build_py) writes
# the package with the gRPC stubs generated from proto/ into lib/ of this build folder, so that the
# tests and the example run from the build tree with PYTHONPATH=build/clients/python/lib, nothing
# installed. The interpreter is Debian's, which has python3-grpcio and python3-protobuf.
set(DEM_PYTHON /usr/bin/python3 CACHE FILEPATH "Python of clients/python (Debian's python3)")
find_program(GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
set(PY_LIB ${CMAKE_CURRENT_BINARY_DIR}/lib)
set(PY_STAMP ${PY_LIB}/tumbler_dem/_proto/dem/v1/dem_pb2_grpc.py)
file(GLOB PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tumbler_dem/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/proto_extra/*.proto)
add_custom_command(
  OUTPUT ${PY_STAMP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${PY_LIB}
  COMMAND ${CMAKE_COMMAND} -E env PROTOC=${Protobuf_PROTOC_EXECUTABLE}
          GRPC_PYTHON_PLUGIN=${GRPC_PYTHON_PLUGIN} PYTHONDONTWRITEBYTECODE=1
          ${DEM_PYTHON} setup.py -q build_py --force --build-lib ${PY_LIB}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  DEPENDS setup.py ${PY_SOURCES} ${PROJECT_SOURCE_DIR}/proto/dem/v1/dem.proto
          ${PROJECT_SOURCE_DIR}/client/plot/dem_compare.py
  COMMENT "tumbler_dem: Python package and gRPC stubs")
add_custom_target(tumbler_dem_python ALL DEPENDS ${PY_STAMP})

if(BUILD_TESTING AND TARGET demd)
  # The pytest suite against a real demd on loopback (tests/conftest.py starts it).
  add_test(NAME python_client
           COMMAND ${DEM_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_client PROPERTIES TIMEOUT 300 ENVIRONMENT
    "PYTHONPATH=${PY_LIB};DEMD_PATH=$<TARGET_FILE:demd>;PYTHONDONTWRITEBYTECODE=1")
  # The two offline installs the README gives: pip --target, and pip in a venv.
  add_test(NAME python_client_install
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/install_test.sh ${DEM_PYTHON}
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_client_install PROPERTIES TIMEOUT 300)
endif()
