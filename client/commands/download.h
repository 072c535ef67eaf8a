// One verified download of a FetchResult stream, the result file or its XDMF view: the chunks go
// to a temporary file next to the target, a broken stream is resumed at its offset, and the file
// is renamed into place only when its size and SHA-256 match what the server announced.
#pragma once

#include <string>

#include "client/commands.h"

namespace dem::client {

struct DownloadSpec {
  std::string action;                   // "fetch j-000001", what messages begin with
  dem::v1::FetchResultRequest request;  // id and xdmf_for; the offset is the download's
  std::string target;
  // A stream that announces this SHA-256 is not what was asked for: a server that predates
  // xdmf_for ignores it and sends the result file.
  std::string refused_sha256;
  // NOT_FOUND before any data returns kExitNotFound without a message: the caller explains.
  bool quiet_not_found = false;
};

struct Downloaded {
  int code = kExitOk;  // demctl's exit code; kExitOk once the file is in place
  std::string sha256;  // of the file in place
};

// Prints "<target>: N bytes, sha256 H (verified)" on ctx.out (with ctx.ndjson a JSON line with
// path, size_bytes, sha256), or the error on ctx.err.
Downloaded Download(Context& ctx, const DownloadSpec& spec);

}  // namespace dem::client
