# common/: small pieces shared by core/, demd and demctl, none of which depends on core/.
# dem_status: Status/StatusOr (header only).
add_library(dem_status INTERFACE)
target_include_directories(dem_status INTERFACE ${PROJECT_SOURCE_DIR})
# dem_common: the result checksum (SHA-256).
add_library(dem_common STATIC sha256.cc)
target_include_directories(dem_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem_common PUBLIC dem_status OpenSSL::Crypto)
# dem_version: the version and git commit of the build (common/version.h), regenerated at every
# build and rewritten only when it changes.
set(DEM_GIT_COMMIT "" CACHE STRING "git commit to report; empty = ask git at build time")
set(DEM_VERSION_SOURCE ${CMAKE_CURRENT_BINARY_DIR}/version_info.cc)
add_custom_target(dem_version_info
  COMMAND ${CMAKE_COMMAND} -DOUT=${DEM_VERSION_SOURCE} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DVERSION=${PROJECT_VERSION} -DBUILD_TYPE=${CMAKE_BUILD_TYPE} -DISA=${DEM_ISA_LEVEL}
          "-DCOMPILER=${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
          -DGIT_COMMIT=${DEM_GIT_COMMIT} -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${DEM_VERSION_SOURCE}
  COMMENT "version: commit of the source tree"
  VERBATIM)
add_library(dem_version STATIC version.cc ${DEM_VERSION_SOURCE})
add_dependencies(dem_version dem_version_info)
target_include_directories(dem_version PUBLIC ${PROJECT_SOURCE_DIR})
