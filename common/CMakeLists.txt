# dem_common: small pieces shared by demd and demctl (the result checksum).
add_library(dem_common STATIC sha256.cc)
target_include_directories(dem_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem_common PUBLIC OpenSSL::Crypto)
