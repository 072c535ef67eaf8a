#include "client/commands/download.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "client/commands/command_util.h"
#include "common/sha256.h"

namespace dem::client {
namespace {

using dem::v1::Job;

// Writes all of `data` to fd, retrying on short writes and EINTR.
bool WriteAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(static_cast<size_t>(n));
  }
  return true;
}

// Owns the temporary download file and removes it unless it was renamed into place.
class TempFile {
 public:
  TempFile() = default;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  // Creates "<target>.part-XXXXXX" in the target's directory so the final rename stays on one
  // file system and is atomic.
  bool Create(const std::string& target) {
    std::string pattern = target + ".part-XXXXXX";
    std::vector<char> buffer(pattern.begin(), pattern.end());
    buffer.push_back('\0');
    fd_ = ::mkstemp(buffer.data());
    if (fd_ < 0) return false;
    path_ = buffer.data();
    return true;
  }

  // Flushes, gives the file the permissions a plain create would have (mkstemp makes it 0600),
  // closes and renames it to target.
  bool Commit(const std::string& target) {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    if (::fchmod(fd_, 0666 & ~mask) != 0 || ::fsync(fd_) != 0) return false;
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) return false;
    if (::rename(path_.c_str(), target.c_str()) != 0) return false;
    path_.clear();
    return true;
  }

  int fd() const { return fd_; }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

// What has arrived so far, over every resumed stream.
struct Progress {
  Sha256 sha;
  std::int64_t written = 0;
  std::optional<std::int64_t> total;
  std::string expected_sha;
  std::string verified_sha;  // set once size and SHA-256 matched
};

// Why a stream was abandoned (empty: it was not), and the exit code that goes with it.
struct StreamError {
  std::string why;
  int code = kExitJobFailed;
};

// Appends the stream's chunks to the temporary file; stops at the first chunk that does not fit
// what came before. `got_data`: whether any chunk arrived.
StreamError ReadChunks(grpc::ClientReaderInterface<dem::v1::ResultChunk>& reader,
                       const TempFile& temp, const DownloadSpec& spec, Progress& dl,
                       bool& got_data) {
  dem::v1::ResultChunk chunk;
  while (reader.Read(&chunk)) {
    got_data = true;
    if (!spec.refused_sha256.empty() && chunk.sha256() == spec.refused_sha256) {
      return {
          "the server sent the result file, not the XDMF view: it predates "
          "FetchResultRequest.xdmf_for (use --no-xdmf)",
          kExitServerError};
    }
    if (!dl.total) {
      dl.total = chunk.total_size();
      dl.expected_sha = chunk.sha256();
    } else if (chunk.total_size() != *dl.total || chunk.sha256() != dl.expected_sha) {
      return {"the server changed the file's size or SHA-256 during the transfer"};
    }
    if (chunk.offset() != dl.written) {
      return {"chunk at offset " + std::to_string(chunk.offset()) + ", expected " +
              std::to_string(dl.written)};
    }
    if (dl.written + static_cast<std::int64_t>(chunk.data().size()) > *dl.total)
      return {"the server sent more than the announced " + std::to_string(*dl.total) + " bytes"};
    if (!WriteAll(temp.fd(), chunk.data()))
      return {"cannot write " + temp.path() + ": " + std::strerror(errno), kExitLocalIo};
    dl.sha.Update(chunk.data());
    dl.written += static_cast<std::int64_t>(chunk.data().size());
  }
  return {};
}

// Size and SHA-256 of the whole download against what the server announced; the file is moved
// into place only if both match.
int VerifyAndCommit(Context& ctx, const std::string& action, const std::string& target,
                    Progress& dl, TempFile& temp) {
  if (!dl.total)
    return Fail(ctx, action + ": the server sent no data; nothing written", kExitJobFailed);
  if (dl.written != *dl.total) {
    return Fail(ctx,
                action + ": size mismatch: received " + std::to_string(dl.written) +
                    " bytes, the server announced " + std::to_string(*dl.total) +
                    "; nothing written to " + target,
                kExitJobFailed);
  }
  const std::string actual_sha = dl.sha.HexDigest();
  std::string expected_lower = dl.expected_sha;
  std::transform(expected_lower.begin(), expected_lower.end(), expected_lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (actual_sha != expected_lower) {
    return Fail(ctx,
                action + ": SHA-256 mismatch: received " + actual_sha + ", the server announced " +
                    (dl.expected_sha.empty() ? "(none)" : dl.expected_sha) +
                    "; nothing written to " + target,
                kExitJobFailed);
  }
  if (!temp.Commit(target)) {
    return Fail(ctx,
                action + ": cannot move the download to " + target + ": " + std::strerror(errno),
                kExitLocalIo);
  }
  dl.verified_sha = actual_sha;
  if (ctx.ndjson) {
    ctx.out << "{\"path\":" << JsonQuoted(target) << ",\"size_bytes\":" << dl.written
            << ",\"sha256\":\"" << actual_sha << "\",\"verified\":true}\n";
  } else {
    ctx.out << target << ": " << dl.written << " bytes, sha256 " << actual_sha << " (verified)\n";
  }
  ctx.out.flush();
  return kExitOk;
}

}  // namespace

Downloaded Download(Context& ctx, const DownloadSpec& spec) {
  const std::string& action = spec.action;
  const std::string& target = spec.target;
  TempFile temp;
  if (!temp.Create(target)) {
    return {Fail(ctx,
                 action + ": cannot create a temporary file next to " + target + ": " +
                     std::strerror(errno),
                 kExitLocalIo),
            ""};
  }
  Progress dl;
  int failures = 0;
  for (;;) {
    grpc::ClientContext call;
    PrepareStream(ctx, call);
    dem::v1::FetchResultRequest request = spec.request;
    request.set_offset(dl.written);  // resumes a broken download where it stopped
    auto reader = ctx.stub.FetchResult(&call, request);
    bool got_data = false;
    const StreamError bad = ReadChunks(*reader, temp, spec, dl, got_data);
    if (!bad.why.empty()) {
      call.TryCancel();
      reader->Finish();
      return {Fail(ctx, action + ": " + bad.why + "; nothing written to " + target, bad.code), ""};
    }
    const grpc::Status status = reader->Finish();
    if (status.ok()) break;
    if (got_data) failures = 0;
    if (IsRenewal(status) && got_data) continue;  // the stream's deadline: resume at the offset
    if (spec.quiet_not_found && !dl.total && status.error_code() == grpc::StatusCode::NOT_FOUND)
      return {kExitNotFound, ""};
    if (!IsTransient(status) || !dl.total || failures >= ctx.max_reconnects)
      return {FailStatus(ctx, action, status), ""};
    ++failures;
    ctx.err << "demctl: " << action << ": stream broken (" << status.error_message()
            << "), resuming at byte " << dl.written << " (attempt " << failures << " of "
            << ctx.max_reconnects << ")\n";
    ctx.err.flush();
    std::this_thread::sleep_for(Backoff(ctx, failures));
    Job job;
    const grpc::Status probe = GetJob(ctx, spec.request.id(), &job, /*wait_for_server=*/true);
    if (!probe.ok()) return {FailReconnect(ctx, action, probe), ""};
  }
  const int code = VerifyAndCommit(ctx, action, target, dl, temp);
  return {code, dl.verified_sha};
}

}  // namespace dem::client
