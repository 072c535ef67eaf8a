cmake_minimum_required(VERSION 3.22)
project(tumbler_dem VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
# Release keeps asserts off; the engine's hot loops are built with -O3 for a fixed instruction-set
# level, never -march=native, so that results do not depend on the build host (same spec, seed and
# threads give the same arrays). On x86-64 that level is x86-64-v3 (AVX2 and FMA, every x86 server
# CPU since 2013): its three-operand and fused multiply-add forms take about a fifth of the
# instructions out of the contact loop (bench/RESULTS.md). DEM_ISA=baseline builds for any x86-64;
# demd checks the CPU at start-up and says so if it lacks the level it was built for.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(DEM_ISA "x86-64-v3" CACHE STRING "x86-64 ISA level of the build: x86-64-v3 or baseline")
set(DEM_ISA_LEVEL "${CMAKE_SYSTEM_PROCESSOR}")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(DEM_ISA_LEVEL "x86-64")
  if(DEM_ISA STREQUAL "x86-64-v3")
    add_compile_options(-march=x86-64-v3)
    add_compile_definitions(DEM_ISA_X86_64_V3=1)
    # The build also carries an AVX-512 version of the contact law, chosen at run time
    # (core/engine/simd_level.h). Its 8-lane vectors pass through templates that are only ever
    # inlined into code with that target, so GCC's note that such a call would change the ABI
    # concerns calls that never happen.
    add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-psabi>)
    set(DEM_ISA_LEVEL "x86-64-v3")
  endif()
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# Sanitizer builds (scripts/test-sanitizers, scripts/fuzz): DEM_SANITIZE is a -fsanitize= list,
# e.g. "address,undefined" or "thread"; those scripts build RelWithDebInfo at -O1 without NDEBUG,
# so that asserts run too. UB stops the test at once instead of printing and going on. GCC leaves
# float-to-int overflow out of "undefined"; the engine's casts of positions need it checked.
set(DEM_SANITIZE "" CACHE STRING "Sanitizers to build with (-fsanitize=...), empty for none")
if(DEM_SANITIZE)
  set(dem_sanitize_flags -fsanitize=${DEM_SANITIZE} -fno-omit-frame-pointer)
  if(DEM_SANITIZE MATCHES "undefined")
    list(APPEND dem_sanitize_flags -fno-sanitize-recover=undefined)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      list(APPEND dem_sanitize_flags -fsanitize=float-cast-overflow
           -fno-sanitize-recover=float-cast-overflow)
    endif()
  endif()
  add_compile_options(${dem_sanitize_flags})
  add_link_options(${dem_sanitize_flags})
endif()
# libFuzzer targets (tests/fuzz, scripts/fuzz): clang only, with every library instrumented for
# coverage.
option(DEM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang)" OFF)
if(DEM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DEM_FUZZ=ON needs clang (-fsanitize=fuzzer): configure with CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C HL)
find_package(SQLite3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
include(GNUInstallDirs)
# BUILD_TESTING (CTest's switch, default ON) builds tests/ and needs GoogleTest; OFF builds and
# installs the programs alone.
include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
endif()

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(clients/python)
add_subdirectory(bench)
add_subdirectory(deploy)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(DEM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
