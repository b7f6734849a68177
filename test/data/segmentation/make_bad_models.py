#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes the small ONNX files test_dnn_segmenter loads to check that models of the wrong shape
are refused at start-up: identity_3ch.onnx (3 channels out, not 1 probability map) and
logits_out_of_range.onnx (one channel of raw values, not probabilities).
Run with any Python that has the onnx package (tools/model/fetch-model's venv has it)."""
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

here = os.path.dirname(os.path.abspath(__file__))


def save(graph, name):
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)],
                              producer_name="lfslam make_bad_models")
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, os.path.join(here, name))


inp = helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 256, 256])
out3 = helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, 3, 256, 256])
save(helper.make_graph([helper.make_node("Identity", ["input"], ["output"])], "identity_3ch",
                       [inp], [out3]), "identity_3ch.onnx")

# 1x1 convolution summing the channels times 10 plus 5: one channel, values far above 1.
w = numpy_helper.from_array(np.full((1, 3, 1, 1), 10.0, dtype=np.float32), "w")
b = numpy_helper.from_array(np.array([5.0], dtype=np.float32), "b")
out1 = helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, 1, 256, 256])
save(helper.make_graph([helper.make_node("Conv", ["input", "w", "b"], ["output"],
                                         kernel_shape=[1, 1])],
                       "logits", [inp], [out1], [w, b]), "logits_out_of_range.onnx")
sys.exit(0)
