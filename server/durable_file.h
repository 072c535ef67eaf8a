// fsync by path, for the writes that must survive a crash once their name says they are complete
// (results, checkpoints): the file before its rename, the directory after it.
#pragma once

#include <string>

namespace dem {

// fsync of a file (`directory` false) or a directory; false with errno set on failure.
bool FsyncPath(const std::string& path, bool directory);

}  // namespace dem
