# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_segmentation_dnn: the person-segmentation network (OpenCV DNN) with the HOG detector.
include(GNUInstallDirs)
add_library(lfslam_segmentation_dnn dnn_options.cpp person_network.cpp dnn_segmenter.cpp
            onnx_check.cpp)
target_link_libraries(lfslam_segmentation_dnn PUBLIC lfslam_segmentation opencv_dnn
                      opencv_objdetect opencv_imgproc)
target_compile_definitions(
  lfslam_segmentation_dnn
  PRIVATE LFSLAM_SOURCE_MODEL_DIR="${CMAKE_SOURCE_DIR}/models"
          LFSLAM_INSTALLED_MODEL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/lfslam/models")
