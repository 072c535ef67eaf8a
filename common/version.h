// What build this is: the project version, the git commit it was built from, and how it was built.
// demd and demctl print it for --version; results will record it as provenance. The values come
// from a source that cmake/write_version.cmake generates at build time.
#pragma once

#include <string>
#include <string_view>

namespace dem {

std::string_view ProjectVersion();  // e.g. "0.1.0" (CMakeLists.txt project())
// Short commit hash, with "-dirty" when tracked files differed from it; "unknown" when built
// outside a git checkout without -DDEM_GIT_COMMIT.
std::string_view GitCommit();
std::string_view BuildType();  // CMAKE_BUILD_TYPE: Release, Debug, ...
std::string_view IsaLevel();   // x86-64-v3 or baseline (DEM_ISA)
std::string_view Compiler();   // e.g. "GNU 12.2.0"

// "PROGRAM VERSION (commit C; BUILD_TYPE, COMPILER, ISA)": the --version line.
std::string VersionLine(std::string_view program);

}  // namespace dem
