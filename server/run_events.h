// The engine's progress reports and mean-field frames as the JobEvents that watchers receive.
// demd's workers push them into a job's event log; `demd run --events FILE` appends them to a file
// as JSON lines, which is how a batch job (the Slurm backend) streams its progress to demd.
#pragma once

#include <cstdio>
#include <string>

#include "common/status.h"
#include "core/run/run_simulation.h"
#include "dem/v1/dem.pb.h"

namespace dem {

v1::Progress ProgressToProto(const RunProgress& p);
v1::MeanFieldFrame FrameToProto(const FieldFrame& f);

// Appends one JobEvent per line (protobuf JSON, no seq: the reader numbers them), flushed after
// each, so that a reader polling the file sees whole lines only up to the last newline.
class EventFileWriter {
 public:
  // Opens `path` for appending (a resumed run adds to its first attempt's lines).
  static StatusOr<std::unique_ptr<EventFileWriter>> Open(const std::string& path);
  ~EventFileWriter();
  void Write(const v1::JobEvent& event);

 private:
  explicit EventFileWriter(std::FILE* file) : file_(file) {}
  std::FILE* file_;
};

// Reads the lines an EventFileWriter appended since `*offset` (bytes), advancing it past the last
// complete line; a line that does not parse is skipped (a torn write of a killed run).
std::vector<v1::JobEvent> ReadNewEvents(const std::string& path, int64_t* offset);

}  // namespace dem
