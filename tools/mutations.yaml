# Plausible bugs for tools/mutate (docs/testing.md): each is put into a scratch copy alone, and the
# named GoogleTest programs must catch it. `find` must occur exactly once in `file`. A survivor
# that is harmless keeps its entry with a `note` saying why; a survivor that is not gets a test.

# ---- The synchronizer (drivers/synchronizer.cpp) ------------------------------------------
- id: sync-causality
  file: drivers/synchronizer.cpp
  find: "if (raw.host_time_ns < by_id->time_ns) {"
  replace: "if (false) {"
  bug: a frame that arrives before its trigger is accepted
  tests: test_synchronizer
- id: sync-attribution-half-period
  file: drivers/synchronizer.cpp
  find: "if (absDiff(error, 0) * 4 >= options.period_ns) {"
  replace: "if (absDiff(error, 0) * 2 >= options.period_ns) {"
  bug: a stamp up to half a period off is still attributed to the trigger
  tests: test_synchronizer
- id: sync-no-reorder-window
  file: drivers/frame_id_counter.cpp
  find: "if (backward <= reorder_window_ && backward <= newest_) {"
  replace: "if (false) {"
  bug: an overtaken (slightly older) id counts forward by a whole id cycle
  tests: [test_frame_id_counter, test_synchronizer]
- id: sync-clock-not-tracked
  file: drivers/synchronizer.cpp
  find: "cam.clock_offset_ns += error / kClockGainDivisor;"
  replace: ""
  bug: the camera clock's drift is not followed
  tests: test_synchronizer
- id: sync-tolerance-doubled
  file: drivers/synchronizer.cpp
  find: "if (absDiff(error, 0) > options.timestamp_tolerance_ns) {"
  replace: "if (absDiff(error, 0) > 2 * options.timestamp_tolerance_ns) {"
  bug: stamps twice the tolerance off are not flagged
  tests: test_synchronizer
- id: sync-repeated-trigger-accepted
  file: drivers/synchronizer.cpp
  find: "(event.seq <= history.back().seq || event.time_ns < history.back().time_ns)) {"
  replace: "(event.seq < history.back().seq || event.time_ns < history.back().time_ns)) {"
  bug: a repeated trigger seq opens a second snapshot
  tests: test_synchronizer
- id: sync-late-never-flagged
  file: drivers/synchronizer.cpp
  find: "if (problem == FrameProblem::kOk && held.raw.host_time_ns > pending.late_after_ns)"
  replace: "if (false)"
  bug: late frames are reported as on time
  tests: test_synchronizer
- id: sync-after-deadline-placed
  file: drivers/synchronizer.cpp
  find: "if (held.raw.host_time_ns > pending.deadline_ns) {"
  replace: "if (false) {"
  bug: a frame after its snapshot's deadline is still placed
  tests: test_synchronizer
- id: sync-second-frame-overwrites
  file: drivers/synchronizer.cpp
  find: "if (slot.filled) {  // a second frame for the same trigger"
  replace: "if (false) {"
  bug: a second frame for the same trigger replaces the first
  tests: test_synchronizer
  note: >-
    Survives, and is harmless: two frames reach one slot only when a camera's frames are placed
    again after a change of id offset, which takes three frames, so the older frame's snapshot
    is past its deadline (two periods) by then and normally already emitted. Only with a deadline
    tick that is late could the second frame replace the first, and that one came from the
    offset that three frames confirmed.
- id: sync-offset-change-on-two
  file: drivers/synchronizer.cpp
  find: "cam.had_offset && offset != cam.offset ? kFramesToChangeOffset : kFramesToArm;"
  replace: "kFramesToArm;"
  bug: a changed id offset is accepted on two frames instead of three
  tests: test_synchronizer
- id: sync-skipped-id-as-missing
  file: drivers/synchronizer.cpp
  find: "!slot.came_too_late && cam.have_matched && cam.newest_matched_seq > seq;"
  replace: "false;"
  bug: a skipped id is reported as a missing frame, not an id gap
  tests: test_synchronizer

- id: ids-overtaken-gap-kept
  file: drivers/frame_id_counter.cpp
  find: "if (gaps_ > 0) --gaps_;"
  replace: ""
  bug: an overtaken frame leaves its id counted as a gap (health's id gaps too high)
  tests: test_frame_id_counter
- id: ids-late-repeat-accepted
  file: drivers/frame_id_counter.cpp
  find: "if (recent_ & bit) return std::nullopt;  // that late frame came already"
  replace: ""
  bug: a late frame delivered twice is taken twice
  tests: test_frame_id_counter
- id: ids-wrap-skips-zero-ignored
  file: drivers/frame_id_counter.cpp
  find: ": cycle_((modulus == 0 ? uint64_t{1} << 32 : modulus) - (skips_zero ? 1 : 0)),"
  replace: ": cycle_(modulus == 0 ? uint64_t{1} << 32 : modulus),"
  bug: GigE's wrap from 65535 to 1 taken as a lost id
  tests: [test_frame_id_counter, test_synchronizer]

# ---- The camera monitor (daemon/camera_monitor.cpp) ------------------------------------------
- id: monitor-silence-limit-doubled
  file: daemon/camera_monitor.cpp
  find: "} else if (quiet_ns > silent_after_ns_) {"
  replace: "} else if (quiet_ns > 2 * silent_after_ns_) {"
  bug: a camera is called silent only after twice sync.silent_after_s
  tests: test_camera_monitor
- id: monitor-silent-from-epoch
  file: daemon/camera_monitor.cpp
  find: "const int64_t quiet_ns = now_ns - (last > 0 ? last : started_ns_);"
  replace: "const int64_t quiet_ns = now_ns - last;"
  bug: a camera without a frame yet counts its silence from the clock's zero, not from the start
  tests: test_camera_monitor
- id: monitor-lost-ignored
  file: daemon/camera_monitor.cpp
  find: "if (k < lost.size() && lost[k]) {"
  replace: "if (false) {"
  bug: a camera whose control is lost is reported silent, not lost
  tests: test_camera_monitor
- id: monitor-silences-counted-each-update
  file: daemon/camera_monitor.cpp
  find: "    if (next == c.state) continue;\n"
  replace: "    if (next == c.state && next != CameraState::kSilent) continue;\n"
  bug: one silence is counted (and logged) at every update
  tests: test_camera_monitor
- id: monitor-bad-frames-uncounted
  file: daemon/camera_monitor.cpp
  find: "if (!good) ++c.bad_frames;"
  replace: ""
  bug: bad frames are not counted
  tests: test_camera_monitor
- id: monitor-never-degraded
  file: daemon/camera_monitor.cpp
  find: "if (c->state != CameraState::kOk) return true;"
  replace: ""
  bug: the daemon never reports degraded
  tests: test_camera_monitor

# ---- The daemon's config (daemon/daemon_options.cpp) -------------------------------------------
- id: options-late-ms-as-us
  file: daemon/daemon_options.cpp
  find: "faults.late_ns = static_cast<int64_t>(late_ms * 1e6);"
  replace: "faults.late_ns = static_cast<int64_t>(late_ms * 1e3);"
  bug: driver.faults[].late_ms taken as microseconds
  tests: test_daemon_options
- id: options-skew-sign-lost
  file: daemon/daemon_options.cpp
  find: "faults.skew_ns = static_cast<int64_t>(skew_ms * 1e6);"
  replace: "faults.skew_ns = static_cast<int64_t>(std::abs(skew_ms) * 1e6);"
  bug: a negative skew_ms becomes positive
  tests: test_daemon_options
- id: options-binning-unread
  file: daemon/daemon_options.cpp
  find: "a.read(\"binning\", o.binning, 1, 16);"
  replace: "int binning = 1;\n  a.read(\"binning\", binning, 1, 16);"
  bug: driver.aravis.binning is accepted but never reaches the cameras
  tests: test_daemon_options
- id: options-packet-size-unread
  file: daemon/daemon_options.cpp
  find: "a.read(\"packet_size\", o.packet_size, 0, 65535);"
  replace: "int packet_size = 0;\n  a.read(\"packet_size\", packet_size, 0, 65535);"
  bug: driver.aravis.packet_size is accepted but never reaches the cameras
  tests: test_daemon_options
- id: options-exposure-unread
  file: daemon/daemon_options.cpp
  find: "a.read(\"exposure_us\", o.exposure_us, 1.0, 1e7);"
  replace: "double exposure_us = 5000;\n  a.read(\"exposure_us\", exposure_us, 1.0, 1e7);"
  bug: driver.aravis.exposure_us is accepted but never reaches the cameras
  tests: test_daemon_options
- id: options-margin-ms-as-s
  file: daemon/daemon_options.cpp
  find: "o.trigger.free_run.margin_ns = static_cast<int64_t>(margin_ms * 1e6);"
  replace: "o.trigger.free_run.margin_ns = static_cast<int64_t>(margin_ms * 1e9);"
  bug: trigger.free_run.margin_ms taken as seconds
  tests: test_daemon_options

# ---- The tracker's mask (pipeline/tracking/rgbd_tracker.cpp) -----------------------------------
- id: tracker-mask-ignored
  file: pipeline/tracking/rgbd_tracker.cpp
  find: "const cv::Mat& where = mask;"
  replace: "const cv::Mat where;"
  bug: the tracker takes features from the unseen (masked) pixels
  tests: test_tracker
- id: tracker-mask-ignored-on-retry
  file: pipeline/tracking/rgbd_tracker.cpp
  find: "orb_low->detectAndCompute(gray, where, keypoints, descriptors);"
  replace: "orb_low->detectAndCompute(gray, cv::Mat(), keypoints, descriptors);"
  bug: the low-threshold retry on a little-textured image ignores the mask
  tests: test_tracker

# ---- The ring buffer (pipeline/core/ring_buffer.h) -----------------------------------------
- id: ring-pushwait-uncounted
  file: pipeline/core/ring_buffer.h
  find: |-
      bool pushWait(T value) {
          std::unique_lock lock(mutex_);
          ++stats_.pushed;
  replace: |-
      bool pushWait(T value) {
          std::unique_lock lock(mutex_);
  bug: pushWait stops counting what it pushed
  tests: test_ring_buffer
- id: ring-policy-inverted
  file: pipeline/core/ring_buffer.h
  find: "if (policy_ == OverflowPolicy::kDropNewest) return false;"
  replace: "if (policy_ != OverflowPolicy::kDropNewest) return false;"
  bug: drop-oldest drops the newest and the other way round
  tests: test_ring_buffer
- id: ring-closed-push-uncounted
  file: pipeline/core/ring_buffer.h
  find: |-
      if (closed_) {
            ++stats_.dropped;
            return false;
          }
          if (items_.size() >= capacity_) {
  replace: |-
      if (closed_) {
            return false;
          }
          if (items_.size() >= capacity_) {
  bug: a push into a closed buffer is lost without being counted
  tests: test_ring_buffer
- id: ring-max-depth-stale
  file: pipeline/core/ring_buffer.h
  find: |-
      items_.push_back(std::move(value));
          stats_.max_depth = std::max(stats_.max_depth, items_.size());
          lock.unlock();
          ready_.notify_one();
          return true;
        }

        /// Adds `value`, waiting
  replace: |-
      items_.push_back(std::move(value));
          lock.unlock();
          ready_.notify_one();
          return true;
        }

        /// Adds `value`, waiting
  bug: push() stops recording the deepest the buffer got
  tests: test_ring_buffer
- id: ring-close-leaves-producer-waiting
  file: pipeline/core/ring_buffer.h
  find: "    ready_.notify_all();\n    space_.notify_all();\n"
  replace: "    ready_.notify_all();\n"
  bug: close() does not wake a producer waiting for room (a hang at shutdown)
  tests: test_ring_buffer
- id: ring-zero-capacity
  file: pipeline/core/ring_buffer.h
  find: ": capacity_(capacity ? capacity : 1), policy_(policy) {}"
  replace: ": capacity_(capacity), policy_(policy) {}"
  bug: a capacity of 0 holds nothing
  tests: test_ring_buffer

# ---- Trajectory evaluation (pipeline/evaluation/trajectory.cpp) -----------------------------
- id: eval-no-mirror-guard
  file: pipeline/evaluation/trajectory.cpp
  find: "if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) s(2, 2) = -1;"
  replace: ""
  bug: the alignment may mirror the estimate
  tests: test_evaluation
- id: eval-rpe-strict-delta
  file: pipeline/evaluation/trajectory.cpp
  find: "if (walked >= options.delta_m) {"
  replace: "if (walked > options.delta_m) {"
  bug: RPE pairs close at > instead of >= delta
  tests: test_evaluation
- id: eval-rpg-single-segment
  file: pipeline/evaluation/trajectory.cpp
  find: "if (pairs.size() >= 2) {"
  replace: "if (pairs.size() >= 1) {"
  bug: rpg relative errors from a single segment
  tests: test_evaluation
- id: eval-association-tie
  file: pipeline/evaluation/trajectory.cpp
  find: "if (diff_ub <= max_diff && diff_ub < diff_lb) {"
  replace: "if (diff_ub <= max_diff && diff_ub <= diff_lb) {"
  bug: on a tie the later stamp wins the association (evo takes the earlier)
  tests: test_evaluation
- id: eval-association-strict-max
  file: pipeline/evaluation/trajectory.cpp
  find: "if (diff_ub <= max_diff && diff_ub < diff_lb) {"
  replace: "if (diff_ub < max_diff && diff_ub < diff_lb) {"
  bug: a pair exactly max_diff apart is not associated
  tests: test_evaluation
- id: eval-sample-std
  file: pipeline/evaluation/trajectory.cpp
  find: "stats.std = std::sqrt(deviation / n);"
  replace: "stats.std = std::sqrt(deviation / (n - 1));"
  bug: the sample instead of the population standard deviation (evo's)
  tests: test_evaluation
- id: eval-median-upper
  file: pipeline/evaluation/trajectory.cpp
  find: "if (values.size() % 2 == 1) return upper;"
  replace: "return upper;"
  bug: the median of an even count is the upper middle value
  tests: test_evaluation
- id: eval-sim3-no-scale
  file: pipeline/evaluation/trajectory.cpp
  find: "result.scale = with_scale ? (d.asDiagonal() * s).trace() / variance_from : 1.0;"
  replace: "result.scale = 1.0;"
  bug: sim3 alignment leaves the scale alone
  tests: test_evaluation
- id: eval-orientation-not-aligned
  file: pipeline/evaluation/trajectory.cpp
  find: "pose.orientation = (q * pose.orientation).normalized();"
  replace: "pose.orientation = pose.orientation.normalized();"
  bug: the alignment moves the positions but not the orientations
  tests: test_evaluation
- id: eval-tum-quaternion-order
  file: pipeline/evaluation/trajectory.cpp
  find: "Eigen::Quaterniond q(fields[7], fields[4], fields[5], fields[6]);"
  replace: "Eigen::Quaterniond q(fields[4], fields[5], fields[6], fields[7]);"
  bug: TUM's qx qy qz qw read as w x y z
  tests: test_evaluation
- id: eval-rpg-nearest-past
  file: pipeline/evaluation/trajectory.cpp
  find: "if (at != distance.end() && std::abs(*at - target) < best_error) best = at - distance.begin();"
  replace: "if (at != distance.end() && best == gt.size() && std::abs(*at - target) < best_error) best = at - distance.begin();"
  bug: a segment ends at the pose before the target even when the one past it is nearer
  tests: test_evaluation

# ---- The calibration reader (pipeline/core/calibration.cpp) ---------------------------------
- id: calib-chain-order
  file: pipeline/core/calibration.cpp
  find: "if (k > 0) calib.T_cam_cam0_[k] = calib.T_cn_cnm1_[k] * calib.T_cam_cam0_[k - 1];"
  replace: "if (k > 0) calib.T_cam_cam0_[k] = calib.T_cam_cam0_[k - 1] * calib.T_cn_cnm1_[k];"
  bug: the Kalibr chain T_cn_cnm1 composed in the wrong order
  tests: [test_calibration, test_array_geometry]
- id: calib-transform-swapped
  file: pipeline/core/calibration.cpp
  find: "return T_cam_cam0_[to] * T_cam_cam0_[from].inverse();"
  replace: "return T_cam_cam0_[from] * T_cam_cam0_[to].inverse();"
  bug: transform(to, from) returns the inverse
  tests: [test_calibration, test_array_geometry]
- id: calib-reflection-accepted
  file: pipeline/core/calibration.cpp
  find: "if (det < 0) {"
  replace: "if (det < -2) {"
  bug: a reflection is accepted as a rotation
  tests: test_calibration
- id: calib-last-row-unchecked
  file: pipeline/core/calibration.cpp
  find: "if (m(3, 0) != 0 || m(3, 1) != 0 || m(3, 2) != 0 || m(3, 3) != 1) {"
  replace: "if (false) {"
  bug: a transform whose last row is not [0, 0, 0, 1] is accepted
  tests: test_calibration
- id: calib-overlap-off-by-one
  file: pipeline/core/calibration.cpp
  find: "if (o < 0 || o >= n) {"
  replace: "if (o < 0 || o > n) {"
  bug: cam_overlaps may name the camera one past the last
  tests: test_calibration
- id: calib-gap-accepted
  file: pipeline/core/calibration.cpp
  find: "if (k != expected) {"
  replace: "if (false) {"
  bug: cameras numbered with a gap (cam0, cam2) are accepted
  tests: test_calibration
- id: calib-zero-focal
  file: pipeline/core/calibration.cpp
  find: "cam.fx > 0 && cam.fy > 0)) {"
  replace: "cam.fx >= 0 && cam.fy >= 0)) {"
  bug: a zero focal length is accepted
  tests: test_calibration

# ---- The config reader (pipeline/core/config_reader.cpp) ------------------------------------
- id: config-no-upper-bound
  file: pipeline/core/config_reader.cpp
  find: "if (value < min || value > max) {"
  replace: "if (value < min) {"
  bug: a value above its range is accepted
  tests: test_config_reader
- id: config-nested-unknown-key
  file: pipeline/core/config_reader.cpp
  find: "if (kv.second.IsMap()) checkUnread(kv.second, full, read, source);"
  replace: ""
  bug: a misspelt key inside a section is silently ignored
  tests: test_config_reader
- id: config-list-item-unknown-key
  file: pipeline/core/config_reader.cpp
  find: "if (kv.second[i].IsMap()) checkUnread(kv.second[i], item, read, source);"
  replace: ""
  bug: a misspelt key inside a list item (cameras[i]) is silently ignored
  tests: test_config_reader
- id: config-nan-accepted
  file: pipeline/core/config_reader.cpp
  find: "if (!std::isfinite(value)) fail(key, \"must be a finite number, got '\" + node.Scalar() + \"'\");"
  replace: ""
  bug: .nan or .inf accepted as a number
  tests: test_config_reader
- id: config-list-length-unchecked
  file: pipeline/core/config_reader.cpp
  find: "if (count && node.size() != count) {"
  replace: "if (false) {"
  bug: a list of the wrong length is accepted
  tests: test_config_reader
- id: config-row-length-unchecked
  file: pipeline/core/config_reader.cpp
  find: "if (!node[i].IsSequence() || node[i].size() != cols) {"
  replace: "if (!node[i].IsSequence() || node[i].size() < cols) {"
  bug: a row with too many numbers is accepted
  tests: test_config_reader
- id: config-set-at-top-level
  file: pipeline/core/config_reader.cpp
  find: "    node.reset(next);\n"
  replace: "\n"
  bug: --set a.b=v sets b at the top level
  tests: test_config_reader

# ---- The see-through refocus (pipeline/refocus/see_through_refocus.cpp) -----------------------
- id: refocus-dynamic-rays-used
  file: pipeline/refocus/see_through_refocus.cpp
  find: "if (view.mask->ptr<uchar>(my)[mx] == 0) continue;"
  replace: ""
  bug: rays that hit a person in another view are averaged in
  tests: test_see_through_refocus
- id: refocus-occlusion-ignored
  file: pipeline/refocus/see_through_refocus.cpp
  find: "if (view.nearest && view.nearest->ptr<float>(my)[mx] > d + margin) continue;  // occluded"
  replace: ""
  bug: a ray that a nearer static surface hides in that view is used
  tests: test_see_through_refocus
- id: refocus-unseen-one-ray
  file: pipeline/refocus/see_through_refocus.cpp
  find: "unseen_row[x] = rays == 0 ? 255 : 0;"
  replace: "unseen_row[x] = rays <= 1 ? 255 : 0;"
  bug: a pixel one view sees is flagged unseen
  tests: test_see_through_refocus
- id: refocus-truncated-mean
  file: pipeline/refocus/see_through_refocus.cpp
  find: "out_row[x][c] = static_cast<uchar>(std::min(std::floor(mean + 0.5f), 255.0f));"
  replace: "out_row[x][c] = static_cast<uchar>(std::min(std::floor(mean), 255.0f));"
  bug: the mean is truncated instead of rounded (CPU and kernel disagree)
  tests: test_see_through_refocus
- id: refocus-gain-ignored
  file: pipeline/refocus/see_through_refocus.cpp
  find: "sum[static_cast<size_t>(c)] += view.gain[c] * (top + fy * (bottom - top));"
  replace: "sum[static_cast<size_t>(c)] += top + fy * (bottom - top);"
  bug: the per-view gains are not applied
  tests: test_see_through_refocus
- id: refocus-static-reference-resampled
  file: pipeline/refocus/see_through_refocus.cpp
  find: "if (ref_mask[x] != 0) {"
  replace: "if (false) {"
  bug: the reference's own static pixels are replaced by the other views' mean
  tests: test_see_through_refocus
