#include "server/slurm/slurm_batch.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace dem {
namespace {

// Single-quoted for bash.
std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

BatchJobFiles FilesOf(const std::string& data_dir, const std::string& job_id) {
  BatchJobFiles f;
  f.dir = data_dir + "/slurm/" + job_id;
  f.spec = f.dir + "/spec.json";
  f.events = f.dir + "/events.jsonl";
  f.log = f.dir + "/log";
  f.exit_code = f.dir + "/exit_code";
  return f;
}

std::string BatchScript(const std::string& data_dir, const std::string& demd_path,
                        double checkpoint_interval_s, int64_t max_particles,
                        int64_t max_wall_particles) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
       "# Written by demd (--backend slurm): runs one demd job with `demd run`. Argument: the\n"
       "# job id, or @FILE for an array task (its id is line SLURM_ARRAY_TASK_ID+1 of FILE).\n"
       "set -u\n"
       "# Slurm's --signal=B:TERM (the time limit is near) reaches this shell only, and may\n"
       "# come before demd run has started (Slurm sends it up to a minute early): it is held\n"
       "# from the first line and passed on once demd run is there to save and exit 75.\n"
       "stop=0\n"
       "pid=\n"
       "trap 'stop=1; [ -n \"$pid\" ] && kill -TERM $pid 2>/dev/null' TERM\n"
    << "data=" << Quote(data_dir) << "\n"
    << "demd=" << Quote(demd_path) << "\n"
    << "id=$1\n"
       "if [ \"${id#@}\" != \"$id\" ]; then id=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" "
       "\"${id#@}\"); fi\n"
       "dir=\"$data/slurm/$id\"\n"
       "rm -f \"$dir/exit_code\"\n"
       "echo \"$(date -u +%FT%TZ) Slurm job ${SLURM_JOB_ID:-?} on $(hostname) starts $id\" "
       ">>\"$dir/log\"\n"
    << "\"$demd\" run --job-id \"$id\" --spec \"$dir/spec.json\" --out \"$data/results/$id.h5\" "
       "--checkpoint \"$data/checkpoints/$id.h5\" --checkpoint-interval "
    << static_cast<int64_t>(std::max(1.0, checkpoint_interval_s)) << "s "
    << "--events \"$dir/events.jsonl\" --max-particles " << max_particles
    << " --max-wall-particles " << max_wall_particles
    << " >>\"$dir/log\" 2>&1 &\n"
       "pid=$!\n"
       "[ $stop = 1 ] && kill -TERM $pid 2>/dev/null\n"
       "wait $pid\n"
       "rc=$?\n"
       "# A wait cut short by the trap returns 143; the second wait gets demd run's own code.\n"
       "if [ $rc -gt 128 ]; then wait $pid; r=$?; [ $r -ne 127 ] && rc=$r; fi\n"
       "# Killed by that TERM before it could save (143): it runs again from its last\n"
       "# checkpoint, as after a 75.\n"
       "[ $stop = 1 ] && [ $rc = 143 ] && rc=75\n"
       "echo $rc >\"$dir/exit_code.tmp\" && mv \"$dir/exit_code.tmp\" \"$dir/exit_code\"\n"
       "exit $rc\n";
  return s.str();
}

std::vector<std::string> SbatchArgs(const SlurmOptions& o, const BatchRequest& r,
                                    const std::string& data_dir, const std::string& script,
                                    const std::string& array_map) {
  const bool array = r.job_ids.size() > 1;
  std::vector<std::string> a = {
      "--parsable",
      "--job-name=demd-" + r.job_ids.front() + (array ? "-array" : ""),
      "--cpus-per-task=" + std::to_string(r.cpus_per_task),
      "--mem=" + std::to_string(r.memory_mb) + "M",
      "--time=" + std::to_string(r.time_minutes),
      "--signal=B:TERM@" + std::to_string(static_cast<int64_t>(o.signal_margin_s)),
      // demd decides what runs again (from the checkpoint), not Slurm.
      "--no-requeue",
      "--output=" + data_dir + "/slurm/" + (array ? "batch-%A_%a.out" : "batch-%j.out"),
  };
  if (array) a.push_back("--array=0-" + std::to_string(r.job_ids.size() - 1));
  if (!o.partition.empty()) a.push_back("--partition=" + o.partition);
  if (!o.account.empty()) a.push_back("--account=" + o.account);
  a.insert(a.end(), o.extra_args.begin(), o.extra_args.end());
  a.push_back(script);
  a.push_back(array ? "@" + array_map : r.job_ids.front());
  return a;
}

StatusOr<std::string> ParseSbatchOutput(const std::string& out) {
  std::string id = out.substr(0, out.find_first_of(";\n"));
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    return Internal("sbatch printed no job id: '" + out + "'");
  return id;
}

std::map<std::string, SlurmJobStatus> ParseSqueue(const std::string& out) {
  std::map<std::string, SlurmJobStatus> jobs;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    const size_t a = line.find('|'), b = line.find('|', a == std::string::npos ? a : a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    std::string id = line.substr(0, a);
    const SlurmJobStatus st{line.substr(a + 1, b - a - 1), line.substr(b + 1)};
    id.erase(0, id.find_first_not_of(' '));
    const size_t open = id.find("_[");
    if (open == std::string::npos) {
      jobs[id] = st;
      continue;
    }
    // "123_[5-9,12]" (squeue -r normally unfolds these; older versions fold pending tasks).
    std::istringstream ranges(id.substr(open + 2, id.find(']') - open - 2));
    for (std::string range; std::getline(ranges, range, ',');) {
      const size_t dash = range.find('-');
      const long lo = std::atol(range.substr(0, dash).c_str());
      const long hi = dash == std::string::npos ? lo : std::atol(range.substr(dash + 1).c_str());
      for (long t = lo; t <= hi && t - lo < 100000; ++t)
        jobs[id.substr(0, open) + "_" + std::to_string(t)] = st;
    }
  }
  return jobs;
}

SlurmPhase PhaseOf(const std::string& state) {
  static const char* kPending[] = {"PENDING",     "CONFIGURING",   "REQUEUED",    "REQUEUE_HOLD",
                                   "REQUEUE_FED", "RESV_DEL_HOLD", "SPECIAL_EXIT"};
  static const char* kRunning[] = {"RUNNING",   "COMPLETING", "SUSPENDED", "STOPPED",
                                   "SIGNALING", "STAGE_OUT",  "RESIZING"};
  for (const char* s : kPending)
    if (state == s) return SlurmPhase::kPending;
  for (const char* s : kRunning)
    if (state == s) return SlurmPhase::kRunning;
  return SlurmPhase::kEnded;
}

int64_t TimeLimitMinutes(double eta_s, const SlurmOptions& o) {
  const double wanted = 1.5 * std::max(0.0, eta_s) + 600.0;
  return std::max<int64_t>(1, static_cast<int64_t>(std::ceil(std::min(wanted, o.max_time_s) / 60)));
}

int64_t MemoryMb(int64_t estimate_bytes) {
  const double bytes =
      1.25 * static_cast<double>(std::max<int64_t>(0, estimate_bytes)) + 256.0 * 1024 * 1024;
  return static_cast<int64_t>(std::ceil(bytes / (1024.0 * 1024.0)));
}

}  // namespace dem
