// SPDX-License-Identifier: GPL-3.0-or-later
#include "daemon/replay_source.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <lcm/lcm-cpp.hpp>

#include "daemon/raw_snapshot.h"
#include "pipeline/dataset/dataset.h"

namespace lfslam {
namespace fs = std::filesystem;

namespace {

constexpr uint32_t kLogSync = 0xEDA1DA01;  // LCM log event sync word
constexpr size_t kLogHeader = 28;          // sync, eventnum, timestamp, channel and data lengths

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

}  // namespace

// lcm::LogFile, with each event's header checked against the file before LCM reads the event:
// LCM 1.3.1 allocates whatever a header's lengths say, and skips bytes that are no event.
struct ReplaySource::Log {
  lcm::LogFile file;
  int64_t size = 0;
  explicit Log(const std::string& path) : file(path, "r") {}
};

ReplaySource::ReplaySource(const std::string& source, const std::string& channel)
    : source_(source), channel_(channel) {
  std::error_code ec;
  const fs::file_status status = fs::status(source, ec);
  if (source.empty()) throw ReplayError("driver.replay.source: empty (an LCM log or a dataset)");
  if (!fs::exists(status))
    throw ReplayError(source + ": no such file or folder (driver.replay.source)");
  if (fs::is_directory(status)) {
    try {
      dataset_ = std::make_unique<DatasetReader>(source);
    } catch (const std::exception& e) {
      throw ReplayError(std::string("dataset ") + e.what());
    }
  } else {
    if (!fs::is_regular_file(status)) throw ReplayError(source + ": not a file or a folder");
    log_ = std::make_unique<Log>(source);
    if (!log_->file.good())
      throw ReplayError(source + ": cannot open the log: " + std::strerror(errno));
    log_->size = static_cast<int64_t>(fs::file_size(source, ec));
    if (ec) throw ReplayError(source + ": cannot read the log: " + ec.message());
  }
  first_ = dataset_ ? readDataset() : readLog();
  if (first_) return;
  if (dataset_) throw ReplayError(source + ": no snapshot could be read: " + stats_.last_problem);
  if (stats_.events == 0)
    throw ReplayError(source + ": not an LCM log, or an empty one (no event could be read" +
                      (stats_.last_problem.empty() ? "" : ": " + stats_.last_problem) + ")");
  if (stats_.malformed > 0 && channels_.count(channel_))
    throw ReplayError(source + ": no valid raw snapshot on channel " + channel_ + " (" +
                      std::to_string(stats_.malformed) +
                      " malformed; last: " + stats_.last_problem + ")");
  std::string list;
  for (const std::string& c : channels_) list += (list.empty() ? "" : ", ") + c;
  throw ReplayError(source + ": no raw snapshot on channel " + channel_ + "; the log's channels: " +
                    list + " (record with lcm.publish_raw: true, or set driver.replay.channel)");
}

ReplaySource::~ReplaySource() = default;

std::string ReplaySource::describe() const {
  return dataset_ ? "dataset " + source_ : "LCM log " + source_ + ", channel " + channel_;
}

const Calibration* ReplaySource::calibration() const {
  return dataset_ ? &dataset_->calibration() : nullptr;
}

int ReplaySource::reference() const { return dataset_ ? dataset_->reference() : -1; }

std::optional<Snapshot> ReplaySource::next() {
  std::optional<Snapshot> s;
  if (!first_taken_) {
    first_taken_ = true;
    s = std::move(first_);
    first_.reset();
  } else {
    s = dataset_ ? readDataset() : readLog();
  }
  if (s) ++stats_.snapshots;
  return s;
}

void ReplaySource::malformed(const std::string& why) {
  ++stats_.malformed;
  stats_.last_problem = why;
}

std::optional<Snapshot> ReplaySource::readLog() {
  FILE* f = log_->file.getFilePtr();
  // A log still being written grows: its size is looked up again before an end is believed.
  auto grown = [&] {
    std::error_code ec;
    const auto now = fs::file_size(source_, ec);
    if (!ec) log_->size = std::max(log_->size, static_cast<int64_t>(now));
  };
  while (true) {
    const int64_t pos = ftello(f);
    if (pos >= 0 && pos >= log_->size) grown();
    if (pos < 0 || pos >= log_->size) return std::nullopt;
    const std::string at =
        source_ + ": byte " + std::to_string(pos) + " of " + std::to_string(log_->size) + ": ";
    uint8_t h[kLogHeader];
    const size_t got = std::fread(h, 1, sizeof h, f);
    if (fseeko(f, pos, SEEK_SET) != 0) {
      malformed(at + "cannot seek: " + std::strerror(errno));
      return std::nullopt;
    }
    // The rest of the file is no (whole) event: LCM would skip it or read past the end. The
    // replay ends here; what came before is good.
    if (got < sizeof h) {
      stats_.truncated = true;
      malformed(at + "the log ends inside an event header (truncated)");
      return std::nullopt;
    }
    if (be32(h) != kLogSync) {
      stats_.truncated = true;
      malformed(at + "no event starts here (sync word missing): the log is corrupt from here on");
      return std::nullopt;
    }
    const int32_t channel_len = static_cast<int32_t>(be32(h + 20));
    const int32_t data_len = static_cast<int32_t>(be32(h + 24));
    if (channel_len <= 0 || channel_len >= 1000 || data_len < 0) {
      stats_.truncated = true;
      malformed(at + "an event header with impossible lengths: the log is corrupt from here on");
      return std::nullopt;
    }
    const int64_t end = pos + static_cast<int64_t>(kLogHeader) + channel_len + data_len;
    if (end > log_->size) grown();
    if (end > log_->size) {
      stats_.truncated = true;
      malformed(at + "the log ends inside an event (truncated: it needs " +
                std::to_string(end - log_->size) + " more bytes)");
      return std::nullopt;
    }
    const lcm::LogEvent* e = log_->file.readNextEvent();
    if (e == nullptr) {
      stats_.truncated = true;
      malformed(at + "LCM cannot read the event");
      return std::nullopt;
    }
    ++stats_.events;
    channels_.insert(e->channel);
    if (e->channel != channel_) {
      ++stats_.other_events;
      continue;
    }
    try {
      return decodeRawSnapshot(e->data, static_cast<size_t>(e->datalen));
    } catch (const RawSnapshotError& err) {
      malformed(at + "event " + std::to_string(e->eventnum) + " on " + channel_ + ": " +
                err.what());
    }
  }
}

std::optional<Snapshot> ReplaySource::readDataset() {
  while (dataset_index_ < dataset_->size()) {
    const int index = dataset_index_++;
    ++stats_.events;
    try {
      GroundTruthSnapshot gt = dataset_->read(index);
      Snapshot s = std::move(gt.snapshot);
      for (size_t k = 0; k < s.frames.size() && k < gt.masks.size(); ++k)
        s.frames[k].truth_mask = gt.masks[k];
      return s;
    } catch (const DatasetError& e) {
      malformed(e.what());
    }
  }
  return std::nullopt;
}

}  // namespace lfslam
