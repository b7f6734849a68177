// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/camera_array.h"

#include <algorithm>

namespace lfslam {

int64_t CameraStats::silentNs(int64_t now_ns) const {
  if (streaming_since_ns == 0) return 0;
  return std::max<int64_t>(0, now_ns - std::max(streaming_since_ns, last_frame_host_ns));
}

bool CameraArray::reconnect(int camera, std::string* error) {
  if (error != nullptr) *error = "camera " + cameraName(camera) + ": its driver cannot reconnect";
  return false;
}

}  // namespace lfslam
