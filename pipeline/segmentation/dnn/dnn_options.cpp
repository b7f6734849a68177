// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/dnn/dnn_options.h"

#include <filesystem>

namespace lfslam {

std::string personModelDir() {
  // An installed lfslam keeps the models under share/; a build tree uses the source tree's.
  const std::filesystem::path installed = LFSLAM_INSTALLED_MODEL_DIR;
  std::error_code ec;
  if (std::filesystem::is_regular_file(installed / "selfie_segmentation_landscape.onnx", ec))
    return installed.string();
  return LFSLAM_SOURCE_MODEL_DIR;
}

std::string defaultPersonModelPath() {
  return personModelDir() + "/selfie_segmentation_landscape.onnx";
}

}  // namespace lfslam
