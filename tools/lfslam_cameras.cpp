// SPDX-License-Identifier: GPL-3.0-or-later
// lfslam-cameras: bring-up of the camera array (docs/bringup.md). Lists GigE Vision and USB3
// Vision cameras, shows and sets GenICam features, applies the driver.aravis block of an lfslamd
// config, and grabs test snapshots through the Synchronizer to report the array's sync quality.
#include <arv.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "daemon/daemon_options.h"
#include "drivers/aravis/aravis_array.h"
#include "drivers/free_run_trigger.h"
#include "drivers/synchronizer.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/command_line.h"
#include "pipeline/core/config_reader.h"

namespace lfslam {
namespace {

constexpr const char* kDescription =
    "Bring-up of the camera array (docs/bringup.md): lists GigE Vision and USB3 Vision cameras, "
    "shows and sets GenICam features, applies the driver.aravis block of an lfslamd config, and "
    "grabs test snapshots through the Synchronizer to report the array's sync quality. CAMERA: "
    "an IP address (opened by unicast), serial, user id or Aravis device id.";

constexpr const char* kExitCodes =
    "  0  done\n"
    "  1  a camera, config or feature failed (the message names it and why), or grab got no\n"
    "     frames from any camera\n"
    "  2  a bad command line: an unknown command, or a command without its arguments\n";

std::string orDash(const char* text) { return text != nullptr && *text != 0 ? text : "-"; }

ArvDevice* openCamera(const std::string& id) {
  GError* error = nullptr;
  ArvDevice* device = arv_open_device(id.c_str(), &error);
  if (device == nullptr) {
    std::string why = error != nullptr ? error->message : "not found";
    if (error != nullptr) g_error_free(error);
    throw std::runtime_error("camera " + id + ": cannot open: " + why);
  }
  return device;
}

int list() {
  arv_update_device_list();
  const unsigned n = arv_get_n_devices();
  if (n == 0) {
    std::printf("no cameras found\n");
    return 0;
  }
  std::printf("%-32s %-16s %-20s %-16s %-22s %s\n", "ID", "VENDOR", "MODEL", "SERIAL", "ADDRESS",
              "PROTOCOL");
  for (unsigned i = 0; i < n; ++i)
    std::printf("%-32s %-16s %-20s %-16s %-22s %s\n", orDash(arv_get_device_id(i)).c_str(),
                orDash(arv_get_device_vendor(i)).c_str(), orDash(arv_get_device_model(i)).c_str(),
                orDash(arv_get_device_serial_nbr(i)).c_str(),
                orDash(arv_get_device_address(i)).c_str(),
                orDash(arv_get_device_protocol(i)).c_str());
  return 0;
}

// Prints the category `name` and the features under it, indented by depth.
void walk(ArvDevice* device, const std::string& camera, const char* name, int depth) {
  ArvGc* gc = arv_device_get_genicam(device);
  ArvGcNode* node = arv_gc_get_node(gc, name);
  if (node == nullptr) return;
  const std::string indent(static_cast<size_t>(2 * depth), ' ');
  if (ARV_IS_GC_CATEGORY(node)) {
    if (depth > 0) std::printf("%s%s:\n", indent.c_str(), name);
    for (const GSList* f = arv_gc_category_get_features(ARV_GC_CATEGORY(node)); f != nullptr;
         f = f->next)
      walk(device, camera, static_cast<const char*>(f->data), depth + 1);
    return;
  }
  if (!ARV_IS_GC_FEATURE_NODE(node)) return;
  GError* error = nullptr;
  const bool there = arv_gc_feature_node_is_implemented(ARV_GC_FEATURE_NODE(node), &error) &&
                     arv_gc_feature_node_is_available(ARV_GC_FEATURE_NODE(node), &error);
  if (error != nullptr) g_error_free(error);
  if (!there) return;
  std::string value;
  try {
    value = getAravisFeature(device, camera, name);
  } catch (const std::exception&) {
    value = "(not readable)";
  }
  std::printf("%s%s = %s\n", indent.c_str(), name, value.c_str());
}

int features(const std::string& camera, const std::vector<std::string>& names) {
  ArvDevice* device = openCamera(camera);
  int status = 0;
  if (names.empty()) {
    walk(device, camera, "Root", 0);
  } else {
    for (const std::string& name : names) {
      try {
        std::printf("%s = %s\n", name.c_str(), getAravisFeature(device, camera, name).c_str());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "lfslam-cameras: %s\n", e.what());
        status = 1;
      }
    }
  }
  g_object_unref(device);
  return status;
}

int set(const std::string& camera, const std::vector<std::string>& writes) {
  std::vector<std::pair<std::string, std::string>> parsed;
  for (const std::string& w : writes) {
    const size_t eq = w.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument("'" + w + "': expected NAME=VALUE");
    parsed.emplace_back(w.substr(0, eq), w.substr(eq + 1));
  }
  ArvDevice* device = openCamera(camera);
  try {
    for (const auto& [name, value] : parsed) {
      setAravisFeature(device, camera, name, value);
      std::printf("%s = %s\n", name.c_str(), getAravisFeature(device, camera, name).c_str());
    }
  } catch (...) {
    g_object_unref(device);
    throw;
  }
  g_object_unref(device);
  return 0;
}

// The driver.aravis block of an lfslamd config, read by lfslamd's reader (frame rate:
// trigger.rate_hz, as lfslamd sets it). Bring-up comes before calibration: without a
// driver.calibration the document is read as if for the simulated array (which needs none), and
// the cameras, trigger.source and the trigger/master_trigger match are checked here instead.
DaemonOptions readConfig(const std::string& file) {
  ConfigReader probe = ConfigReader::loadFile(file);
  ConfigReader driver = probe.child("driver");
  std::string kind = "sim", calibration, source = "fake";
  driver.read("kind", kind);
  driver.read("calibration", calibration);
  probe.child("trigger").read("source", source);
  if (kind != "aravis")
    throw std::invalid_argument(file + ": driver.kind is " + kind +
                                ", not aravis: no cameras to configure");
  ConfigReader cfg = ConfigReader::loadFile(file);
  const bool bringup = calibration.empty();
  if (bringup) {
    cfg.set("driver.kind", "sim");
    cfg.set("trigger.source", "fake");
  }
  DaemonOptions o = readDaemonOptions(cfg);
  if (bringup) {
    o.driver.kind = "aravis";
    o.trigger.source = source;
    const AravisArrayOptions& a = o.driver.aravis;
    if (a.cameras.empty())
      throw std::invalid_argument(file + ": driver.aravis.cameras: none (- {id: ...})");
    if (a.master >= static_cast<int>(a.cameras.size()))
      throw std::invalid_argument(file + ": driver.aravis.master: " + std::to_string(a.master) +
                                  " is not an index of the " + std::to_string(a.cameras.size()) +
                                  " cameras");
    const bool line = a.master_trigger.rfind("Line", 0) == 0;
    if ((source == "gpio" && !line) || (source == "software" && a.master_trigger != "Software") ||
        (source == "free_run" && a.master_trigger != "free_run"))
      throw std::invalid_argument(file + ": trigger.source " + source +
                                  " does not match driver.aravis.master_trigger " +
                                  a.master_trigger);
  }
  o.driver.aravis.frame_rate_hz = o.trigger.rate_hz;
  return o;
}

int profile(const std::string& file) {
  const DaemonOptions o = readConfig(file);
  const AravisArrayOptions& a = o.driver.aravis;
  for (size_t k = 0; k < a.cameras.size(); ++k) {
    const bool master = static_cast<int>(k) == a.master;
    std::printf("camera %s (index %zu%s):", a.cameras[k].c_str(), k, master ? ", master" : "");
    for (const auto& [name, value] : aravisProfileWrites(a, master))
      std::printf(" %s=%s", name.c_str(), value.c_str());
    for (const auto& [name, value] : a.features) std::printf(" %s=%s", name.c_str(), value.c_str());
    std::printf("\n");
  }
  AravisCameraArray array(a);  // opens and writes; throws naming the camera and feature
  std::printf("%d cameras configured\n", array.size());
  return 0;
}

std::string figures(std::vector<double> v) {
  if (v.empty()) return "none";
  std::sort(v.begin(), v.end());
  char text[64];
  std::snprintf(text, sizeof text, "median %.2f ms, max %.2f ms", v[v.size() / 2], v.back());
  return text;
}

int grab(const std::string& file, int wanted) {
  const DaemonOptions o = readConfig(file);
  const AravisArrayOptions& a = o.driver.aravis;
  const bool software = a.master_trigger == "Software";
  if (!software && a.master_trigger != "free_run")
    throw std::invalid_argument(file + ": driver.aravis.master_trigger " + a.master_trigger +
                                ": grab triggers by Software or takes free_run frames; a "
                                "LineN trigger needs lfslamd's GPIO pulses");
  const int k = static_cast<int>(a.cameras.size());
  const int64_t period_ns = static_cast<int64_t>(1e9 / o.trigger.rate_hz);
  AravisCameraArray array(a);

  SynchronizerOptions so;
  so.cameras = k;
  so.period_ns = period_ns;
  so.late_after_periods = o.sync.late_after_periods;
  so.deadline_periods = o.sync.deadline_periods;
  so.timestamp_tolerance_ns = static_cast<int64_t>(o.sync.timestamp_tolerance_ms * 1e6);
  std::mutex mutex;
  std::vector<Snapshot> snapshots;
  Synchronizer sync(so, [&](Snapshot&& s) {
    for (Frame& f : s.frames) f.image.release();  // only the figures are kept
    std::lock_guard lock(mutex);
    snapshots.push_back(std::move(s));
  });
  FreeRunTriggerOptions fo = o.trigger.free_run;
  fo.master = a.master;
  fo.master_name = a.cameras[static_cast<size_t>(a.master)];
  FreeRunTrigger free_run(fo);
  std::atomic<uint64_t> triggers{0};
  if (!software)
    free_run.start(o.trigger.rate_hz, [&](const TriggerEvent& e) {
      ++triggers;
      sync.onTrigger(e);
    });
  array.start([&](RawFrame&& f) {
    if (!software) free_run.onFrame(f);
    sync.onFrame(std::move(f));
  });
  std::printf("grabbing %d snapshots from %d cameras at %g Hz (%s trigger)\n", wanted, k,
              o.trigger.rate_hz, software ? "software" : "free-run");
  std::map<std::string, int> trigger_errors;
  const int64_t start_ns = monotonicNs();
  const int64_t give_up_ns = start_ns + (wanted + 10) * period_ns * 3 + 5000000000LL;
  for (int64_t next = start_ns + period_ns / 2;; next += period_ns) {
    const timespec at{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
    if (software) {
      if (triggers >= static_cast<uint64_t>(wanted)) break;
      sync.onTrigger({triggers++, monotonicNs()});
      std::string error;
      if (!array.triggerSoftware(&error)) ++trigger_errors[error];
    } else if (triggers >= static_cast<uint64_t>(wanted) || monotonicNs() > give_up_ns) {
      break;
    }
    sync.advanceTo(monotonicNs());
  }
  // The last snapshots' deadline, then everything out.
  std::this_thread::sleep_for(
      std::chrono::nanoseconds(static_cast<int64_t>(period_ns * (so.deadline_periods + 0.5))));
  const std::vector<CameraStats> stats = array.stats();
  array.stop();
  if (!software) free_run.stop();
  sync.flush();

  std::lock_guard lock(mutex);
  // Each camera's clock offset to the trigger times (median over its good frames), so that the
  // spread compares exposures, not clocks.
  std::vector<int64_t> offset(static_cast<size_t>(k), 0);
  for (int c = 0; c < k; ++c) {
    std::vector<int64_t> d;
    for (const Snapshot& s : snapshots) {
      const Frame& f = s.frames[static_cast<size_t>(c)];
      if (f.problem == FrameProblem::kOk) d.push_back(f.camera_time_ns - s.trigger_time_ns);
    }
    if (d.empty()) continue;
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    offset[static_cast<size_t>(c)] = d[d.size() / 2];
  }
  std::vector<double> stamp_spread, arrival_spread, arrival_latency;
  int complete = 0;
  std::vector<std::array<uint64_t, kFrameProblemCount>> problems(static_cast<size_t>(k));
  for (auto& p : problems) p.fill(0);
  for (const Snapshot& s : snapshots) {
    int64_t lo = INT64_MAX, hi = INT64_MIN, alo = INT64_MAX, ahi = INT64_MIN;
    for (int c = 0; c < k; ++c) {
      const Frame& f = s.frames[static_cast<size_t>(c)];
      ++problems[static_cast<size_t>(c)][static_cast<size_t>(f.problem)];
      const int64_t t = f.camera_time_ns - offset[static_cast<size_t>(c)];
      lo = std::min(lo, t);
      hi = std::max(hi, t);
      alo = std::min(alo, f.host_time_ns);
      ahi = std::max(ahi, f.host_time_ns);
    }
    if (!s.complete()) continue;
    ++complete;
    stamp_spread.push_back(static_cast<double>(hi - lo) / 1e6);
    arrival_spread.push_back(static_cast<double>(ahi - alo) / 1e6);
    arrival_latency.push_back(static_cast<double>(ahi - s.trigger_time_ns) / 1e6);
  }
  const SynchronizerStats ss = sync.stats();
  std::printf("snapshots: %zu, complete %d, incomplete %zu\n", snapshots.size(), complete,
              snapshots.size() - static_cast<size_t>(complete));
  std::printf(
      "exposure stamp spread across the array (each camera's clock offset removed, "
      "complete snapshots): %s\n",
      figures(stamp_spread).c_str());
  std::printf("host arrival spread across the array (complete snapshots): %s\n",
              figures(arrival_spread).c_str());
  std::printf("trigger -> last frame of the snapshot on the host (complete snapshots): %s\n",
              figures(arrival_latency).c_str());
  std::printf(
      "synchronizer: %llu triggers, %llu frames unmatched, %llu after the deadline, "
      "%llu re-arms\n",
      static_cast<unsigned long long>(ss.triggers),
      static_cast<unsigned long long>(ss.frames_unmatched),
      static_cast<unsigned long long>(ss.frames_after_deadline),
      static_cast<unsigned long long>(ss.rearms));
  for (int c = 0; c < k; ++c) {
    const CameraStats& st = stats[static_cast<size_t>(c)];
    const auto& p = problems[static_cast<size_t>(c)];
    std::printf(
        "camera %s: frames %llu, bad %llu (incomplete %llu, timeouts %llu), drops %llu (id gaps "
        "%llu, underruns %llu), packets missing %llu resent %llu; in snapshots: ok %llu, "
        "missing %llu, late %llu, bad_status %llu, id_gap %llu, timestamp %llu%s\n",
        a.cameras[static_cast<size_t>(c)].c_str(), static_cast<unsigned long long>(st.frames),
        static_cast<unsigned long long>(st.bad_frames),
        static_cast<unsigned long long>(st.incomplete_frames),
        static_cast<unsigned long long>(st.timeouts),
        static_cast<unsigned long long>(st.id_gaps + st.underruns),
        static_cast<unsigned long long>(st.id_gaps), static_cast<unsigned long long>(st.underruns),
        static_cast<unsigned long long>(st.missing_packets),
        static_cast<unsigned long long>(st.resent_packets),
        static_cast<unsigned long long>(p[static_cast<size_t>(FrameProblem::kOk)]),
        static_cast<unsigned long long>(p[static_cast<size_t>(FrameProblem::kMissing)]),
        static_cast<unsigned long long>(p[static_cast<size_t>(FrameProblem::kLate)]),
        static_cast<unsigned long long>(p[static_cast<size_t>(FrameProblem::kBadStatus)]),
        static_cast<unsigned long long>(p[static_cast<size_t>(FrameProblem::kIdGap)]),
        static_cast<unsigned long long>(p[static_cast<size_t>(FrameProblem::kTimestamp)]),
        st.control_lost ? ", CONTROL LOST" : "");
  }
  for (const auto& [error, count] : trigger_errors)
    std::fprintf(stderr, "lfslam-cameras: %d trigger(s): %s\n", count, error.c_str());
  if (snapshots.empty() ||
      std::all_of(stats.begin(), stats.end(), [](auto& s) { return s.frames == 0; })) {
    std::fprintf(stderr, "lfslam-cameras: no frames from any camera\n");
    return 1;
  }
  return 0;
}

struct Args {
  std::string camera, config;
  std::vector<std::string> names;
  int snapshots = 20;
};

// The commands, each a subcommand with its arguments; returns the exit status.
int run(int argc, char** argv) {
  auto app = makeCommandLine("lfslam-cameras", kDescription, kExitCodes);
  app->require_subcommand(1);
  Args a;
  CLI::App* list_cmd = app->add_subcommand(
      "list",
      "GigE Vision and USB3 Vision cameras (GigE discovery broadcasts on every interface): id, "
      "vendor, model, serial, address");
  CLI::App* features_cmd = app->add_subcommand(
      "features", "a camera's features and values (all, by category, or the NAMEs given)");
  features_cmd->add_option("CAMERA", a.camera, "the camera")->required();
  features_cmd->add_option("NAME", a.names, "features to show");
  CLI::App* set_cmd = app->add_subcommand(
      "set", "writes features (GenICam string form; a command is executed), in order");
  set_cmd->add_option("CAMERA", a.camera, "the camera")->required();
  set_cmd->add_option("NAME=VALUE", a.names, "features to write")->required();
  CLI::App* profile_cmd = app->add_subcommand(
      "profile",
      "opens and configures the cameras of an lfslamd config's driver.aravis block and prints "
      "every write made");
  profile_cmd->add_option("CONFIG", a.config, "an lfslamd config")->required();
  CLI::App* grab_cmd = app->add_subcommand(
      "grab",
      "configures them, triggers N snapshots (software trigger) or takes N (free run) through "
      "the Synchronizer, and reports the sync quality");
  grab_cmd->add_option("CONFIG", a.config, "an lfslamd config")->required();
  grab_cmd->add_option("--snapshots", a.snapshots, "N (default 20)")->check(CLI::Range(1, 1000000));
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  if (list_cmd->parsed()) return list();
  if (features_cmd->parsed()) return features(a.camera, a.names);
  if (set_cmd->parsed()) return set(a.camera, a.names);
  if (profile_cmd->parsed()) return profile(a.config);
  return grab(a.config, a.snapshots);
}

}  // namespace
}  // namespace lfslam

int main(int argc, char** argv) {
  int status = 1;
  try {
    status = lfslam::run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lfslam-cameras: %s\n", e.what());
  }
  arv_shutdown();  // Aravis' interface and device lists
  return status;
}
