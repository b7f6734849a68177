// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/core/snapshot.h"

#include "pipeline/core/clock.h"

namespace lfslam {

const char* toString(FrameProblem problem) {
  switch (problem) {
    case FrameProblem::kOk:
      return "ok";
    case FrameProblem::kMissing:
      return "missing";
    case FrameProblem::kLate:
      return "late";
    case FrameProblem::kBadStatus:
      return "bad_status";
    case FrameProblem::kIdGap:
      return "id_gap";
    case FrameProblem::kTimestamp:
      return "timestamp";
  }
  return "unknown";
}

bool Snapshot::complete() const { return problems() == 0 && !frames.empty(); }

uint32_t Snapshot::problems() const {
  uint32_t bits = 0;
  for (const Frame& f : frames)
    if (f.problem != FrameProblem::kOk) bits |= 1u << static_cast<unsigned>(f.problem);
  return bits;
}

int64_t Snapshot::epochUtime() const { return utime != 0 ? utime : epochMicros(trigger_time_ns); }

}  // namespace lfslam
