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

std::string FindPlotScript(const std::string& name) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  // $DEMCTL_PLOT_SCRIPT is dem_plot.py itself; the other scripts are beside it.
  if (const char* env = std::getenv("DEMCTL_PLOT_SCRIPT"); env != nullptr && *env)
    candidates.push_back(name == "dem_plot.py" ? fs::path(env)
                                               : fs::path(env).parent_path() / name);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / name);
    candidates.push_back(exe.parent_path() / ".." / "share" / "tumbler_dem" / name);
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

int RunPlotScript(std::ostream& err, const std::string& action, const std::string& name,
                  const std::vector<std::string>& args) {
  auto fail = [&](const std::string& message, int code) {
    err << "demctl: " << action << ": " << message << "\n";
    err.flush();
    return code;
  };
  const std::string script = FindPlotScript(name);
  if (script.empty()) {
    return fail("cannot find " + name +
                    " next to demctl or in ../share/tumbler_dem; set DEMCTL_PLOT_SCRIPT to the "
                    "path of dem_plot.py (" +
                    name + " beside it)",
                kExitLocalIo);
  }
  const std::string python = PlotInterpreter();
  std::vector<const char*> argv = {python.c_str(), script.c_str()};
  for (const std::string& a : args) argv.push_back(a.c_str());
  argv.push_back(nullptr);
  std::cout.flush();
  const pid_t pid = ::fork();
  if (pid < 0) return fail(std::string("cannot fork: ") + std::strerror(errno), kExitLocalIo);
  if (pid == 0) {
    // The child writes to demctl's stdout and its errors to demctl's stderr.
    ::execvp(python.c_str(), const_cast<char* const*>(argv.data()));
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

int RunPlot(std::ostream& err, const PlotOptions& options) {
  if (options.input.empty()) {
    err << "demctl: plot: no result file given\n";
    return kExitUsage;
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(options.input, ec)) {
    err << "demctl: plot: cannot read " << options.input << ": no such file\n";
    return kExitUsage;
  }
  return RunPlotScript(err, "plot", "dem_plot.py", {options.input, "-o", options.output_dir});
}

}  // namespace dem::client
