// Human formatting of jobs, progress and mean-field frames for demctl's output.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dem/v1/dem.pb.h"

namespace dem::client {

// Lowercase names used on the command line and in tables: "queued", "running", "succeeded",
// "failed", "cancelled" ("unspecified" for 0).
std::string_view StateName(dem::v1::JobState state);
// Inverse of StateName for the five real states; nullopt for anything else.
std::optional<dem::v1::JobState> ParseStateName(std::string_view name);
bool IsTerminal(dem::v1::JobState state);

// "settling", "warmup", "sampling", "writing" ("-" for unspecified).
std::string_view PhaseName(dem::v1::Phase phase);

// 3.2e6 -> "3.2M", 850 -> "850", 12500 -> "12.5k", 1.5e9 -> "1.5G". "-" for negative or non-finite.
std::string FormatRate(double per_second);
// Wall-clock durations: 5 -> "5s", 185 -> "3m05s", 3720 -> "1h02m"; "--" when negative or unknown.
std::string FormatDuration(double seconds);
// 1536 -> "1.5 KiB", 12 -> "12 B".
std::string FormatBytes(long long bytes);
// Local time "2024-05-01 12:34:56" ("-" for 0). utc=true gives UTC with a trailing 'Z'.
std::string FormatUnixTime(double unix_s, bool utc = false);

// Percent done from step / total_steps, clamped to [0, 100]; 0 when the total is unknown.
double ProgressPercent(const dem::v1::Progress& progress);

// One progress line, e.g.
// "sampling [##########----------]  50.0%  t=1.234 s  ETA 3m05s  3.2M p-steps/s  KE 1.23e-05 J".
// bar_width 0 omits the bar (for narrow terminals).
std::string FormatProgressLine(const dem::v1::Progress& progress, int bar_width = 24);

// One mean-field frame line, e.g.
// "frame  samples 12  angle 27.3 deg  flowing layer 12.1 mm  surface speed 0.083 m/s"; unknown
// (NaN) values show as "n/a".
std::string FormatFrameLine(const dem::v1::MeanFieldFrame& frame);

// The multi-line summary of `demctl status`.
std::string FormatJobSummary(const dem::v1::Job& job);
// `text` with control characters (C0, DEL, C1) written as \xNN, so that a job name cannot move
// the cursor, recolour or retitle the user's terminal.
std::string Printable(std::string_view text);

// The table of `demctl list`: a header row and one row per job, columns aligned.
std::string FormatJobTable(const std::vector<dem::v1::Job>& jobs, bool utc = false);

}  // namespace dem::client
