// demctl plot RESULT.h5: runs client/plot/dem_plot.py on a local result file. No server.
#include "client/commands.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

namespace dem::client {

std::string FindPlotScript() {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("DEMCTL_PLOT_SCRIPT"); env != nullptr && *env)
    candidates.push_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / "dem_plot.py");
    candidates.push_back(exe.parent_path() / ".." / "share" / "tumbler_dem" / "dem_plot.py");
  }
  for (const fs::path& p : candidates)
    if (fs::is_regular_file(p, ec)) return p.string();
  return "";
}

std::string PlotInterpreter() {
  if (const char* env = std::getenv("DEMCTL_PYTHON"); env != nullptr && *env) return env;
  if (::access("/usr/bin/python3", X_OK) == 0) return "/usr/bin/python3";
  return "python3";
}

int RunPlot(std::ostream& err, const PlotOptions& options) {
  auto fail = [&](const std::string& message, int code) {
    err << "demctl: plot: " << message << "\n";
    err.flush();
    return code;
  };
  if (options.input.empty()) return fail("no result file given", kExitUsage);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(options.input, ec))
    return fail("cannot read " + options.input + ": no such file", kExitUsage);
  const std::string script = FindPlotScript();
  if (script.empty()) {
    return fail(
        "cannot find dem_plot.py next to demctl or in the source tree; set "
        "DEMCTL_PLOT_SCRIPT",
        kExitLocalIo);
  }
  const std::string python = PlotInterpreter();
  std::cout.flush();
  const pid_t pid = ::fork();
  if (pid < 0) return fail(std::string("cannot fork: ") + std::strerror(errno), kExitLocalIo);
  if (pid == 0) {
    // The child writes the file list to demctl's stdout and its errors to demctl's stderr.
    ::execlp(python.c_str(), python.c_str(), script.c_str(), options.input.c_str(), "-o",
             options.output_dir.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status)) return fail(python + " " + script + " was killed", kExitLocalIo);
  switch (WEXITSTATUS(status)) {
    case 0: return kExitOk;
    case 2: return kExitUsage;  // the script said why
    case 127: return fail("cannot run " + python + " (set DEMCTL_PYTHON)", kExitLocalIo);
    default:
      return fail(script + " failed (exit " + std::to_string(WEXITSTATUS(status)) +
                      "); it needs python3 with matplotlib, h5py and numpy (Debian: "
                      "python3-matplotlib python3-h5py, scripts/install-deps)",
                  kExitLocalIo);
  }
}

}  // namespace dem::client
