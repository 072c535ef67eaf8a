// demctl fetch ID: the result file, then its XDMF view next to it naming it (both verified).
#include "client/commands.h"

#include <filesystem>
#include <string>

#include "client/commands/command_util.h"
#include "client/commands/download.h"

namespace dem::client {

std::string XdmfTargetFor(const std::string& target) {
  return std::filesystem::path(target).replace_extension(".xmf").string();
}

int RunFetch(Context& ctx, const FetchOptions& options) {
  const std::string target = options.output.empty() ? options.id + ".h5" : options.output;
  const std::string action = "fetch " + options.id;
  const std::string view = XdmfTargetFor(target);
  if (options.xdmf && view == target) {
    return Fail(ctx,
                action + ": " + target +
                    " is the name of its own XDMF view; give the result another extension or "
                    "pass --no-xdmf",
                kExitUsage);
  }
  DownloadSpec result{action, {}, target, "", false};
  result.request.set_id(options.id);
  const Downloaded h5 = Download(ctx, result);
  if (h5.code != kExitOk || !options.xdmf) return h5.code;

  DownloadSpec xdmf{action + " (XDMF view)", result.request, view, h5.sha256, true};
  xdmf.request.set_xdmf_for(std::filesystem::path(target).filename().string());
  const Downloaded xmf = Download(ctx, xdmf);
  if (xmf.code == kExitNotFound) {  // nothing to view: not an error of the fetch
    ctx.err << "demctl: " << action << ": no XDMF view (the job stored neither mean fields nor "
            << "final particles)\n";
    ctx.err.flush();
    return kExitOk;
  }
  return xmf.code;
}

}  // namespace dem::client
