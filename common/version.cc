#include "common/version.h"

namespace dem {

std::string VersionLine(std::string_view program) {
  std::string line(program);
  line += ' ';
  line += ProjectVersion();
  line += " (commit ";
  line += GitCommit();
  line += "; ";
  line += BuildType();
  line += ", ";
  line += Compiler();
  line += ", ";
  line += IsaLevel();
  line += ')';
  return line;
}

}  // namespace dem
