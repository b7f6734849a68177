#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Converts a TFLite image network (NHWC, float) to an ONNX graph (NCHW, opset 13) that
OpenCV 4.6's DNN module loads.

Written for MediaPipe's selfie segmentation models; it knows exactly the operators those use and
refuses anything else by name, so a different model fails here rather than converting wrongly.
The graph is rebuilt in NCHW: weights are transposed once at conversion time and the fp16
weights behind DEQUANTIZE are folded to fp32 constants.

Usage: tflite_to_onnx.py INPUT.tflite OUTPUT.onnx
"""
import argparse
import struct
import sys

import numpy as np
import onnx
import tflite
from onnx import TensorProto, helper, numpy_helper

OPSET = 13


class ConversionError(Exception):
    pass


def op_name(model, op):
    code = model.OperatorCodes(op.OpcodeIndex())
    builtin = max(code.BuiltinCode(), code.DeprecatedBuiltinCode())
    if builtin == tflite.BuiltinOperator.CUSTOM:
        return "CUSTOM:" + code.CustomCode().decode()
    return tflite.opcode2name(builtin)


TFLITE_DTYPES = {
    tflite.TensorType.FLOAT32: np.float32,
    tflite.TensorType.FLOAT16: np.float16,
    tflite.TensorType.INT32: np.int32,
}


def options(op, cls):
    table = op.BuiltinOptions()
    opts = cls()
    opts.Init(table.Bytes, table.Pos)
    return opts


def same_pads(in_size, kernel, stride, dilation=1):
    """TFLite SAME padding for one axis: (begin, end); the extra pixel goes at the end."""
    out = -(-in_size // stride)
    total = max((out - 1) * stride + (kernel - 1) * dilation + 1 - in_size, 0)
    return total // 2, total - total // 2


class Converter:
    def __init__(self, buf):
        self.model = tflite.Model.GetRootAsModel(buf, 0)
        if self.model.SubgraphsLength() != 1:
            raise ConversionError("expected one subgraph, found %d" % self.model.SubgraphsLength())
        self.graph = self.model.Subgraphs(0)
        self.constants = {}  # tensor index -> numpy array in TFLite layout
        self.nodes = []
        self.initializers = []
        self.counter = 0

    # --- tensors -----------------------------------------------------------------------------
    def tensor(self, index):
        return self.graph.Tensors(index)

    def shape(self, index):
        return [int(v) for v in self.tensor(index).ShapeAsNumpy()]

    def name(self, index):
        return "t%d" % index

    def buffer_array(self, index):
        tensor = self.tensor(index)
        data = self.model.Buffers(tensor.Buffer()).DataAsNumpy()
        if isinstance(data, int) or data.size == 0:
            return None
        dtype = TFLITE_DTYPES.get(tensor.Type())
        if dtype is None:
            raise ConversionError("tensor %s: unsupported type %d" % (tensor.Name(), tensor.Type()))
        return np.frombuffer(data.tobytes(), dtype=dtype).reshape(self.shape(index))

    def constant(self, index):
        if index in self.constants:
            return self.constants[index]
        value = self.buffer_array(index)
        if value is None:
            raise ConversionError("tensor %s: expected constant data" % self.tensor(index).Name())
        return value

    def is_constant(self, index):
        return index in self.constants or self.buffer_array(index) is not None

    def add_initializer(self, array, hint):
        self.counter += 1
        name = "%s_%d" % (hint, self.counter)
        self.initializers.append(numpy_helper.from_array(np.ascontiguousarray(array), name))
        return name

    def operand(self, index):
        """The ONNX name of an elementwise operand; constants are re-laid out NHWC -> NCHW."""
        if not self.is_constant(index):
            return self.name(index)
        value = self.constant(index).astype(np.float32)
        if value.ndim == 4:
            value = value.transpose(0, 3, 1, 2)
        elif value.ndim == 1 and value.size > 1:
            value = value.reshape(1, -1, 1, 1)
        elif value.ndim > 1:
            raise ConversionError("elementwise constant of shape %s" % (value.shape,))
        return self.add_initializer(value, "const")

    def fresh(self, hint):
        self.counter += 1
        return "%s_%d" % (hint, self.counter)

    def node(self, op_type, inputs, outputs, **attrs):
        self.nodes.append(helper.make_node(op_type, inputs, outputs, **attrs))

    # --- fused activations -------------------------------------------------------------------
    def activation(self, fused, result, output):
        """Writes `result` -> `output` through the fused activation."""
        if fused == tflite.ActivationFunctionType.NONE:
            self.nodes[-1].output[0] = output  # nothing to apply: the node writes it directly
        elif fused == tflite.ActivationFunctionType.RELU:
            self.node("Relu", [result], [output])
        else:
            raise ConversionError("unsupported fused activation %d" % fused)

    # --- operators ---------------------------------------------------------------------------
    def padded_input(self, x_index, kernel_hw, strides, dilations, padding):
        """Returns (input name, symmetric pads) with an explicit Pad for asymmetric SAME."""
        if padding == tflite.Padding.VALID:
            return self.name(x_index), [0, 0, 0, 0]
        _, height, width, _ = self.shape(x_index)
        top, bottom = same_pads(height, kernel_hw[0], strides[0], dilations[0])
        left, right = same_pads(width, kernel_hw[1], strides[1], dilations[1])
        if top == bottom and left == right:
            return self.name(x_index), [top, left, bottom, right]
        pads = self.add_initializer(
            np.array([0, 0, top, left, 0, 0, bottom, right], dtype=np.int64), "pads")
        padded = self.fresh("padded")
        self.node("Pad", [self.name(x_index), pads], [padded], mode="constant")
        return padded, [0, 0, 0, 0]

    def conv(self, op, depthwise):
        inputs = op.InputsAsNumpy()
        out = self.name(op.OutputsAsNumpy()[0])
        weights = self.constant(inputs[1]).astype(np.float32)
        if depthwise:
            opts = options(op, tflite.DepthwiseConv2DOptions)
            channels = self.shape(inputs[0])[3]
            if weights.shape[3] != channels * opts.DepthMultiplier():
                raise ConversionError("depthwise weights %s for %d channels" % (weights.shape, channels))
            weights = weights.transpose(3, 0, 1, 2)  # 1HWC -> C1HW
            group = channels
        else:
            opts = options(op, tflite.Conv2DOptions)
            weights = weights.transpose(0, 3, 1, 2)  # OHWI -> OIHW
            group = 1
        strides = [opts.StrideH(), opts.StrideW()]
        dilations = [opts.DilationHFactor(), opts.DilationWFactor()]
        x, pads = self.padded_input(inputs[0], weights.shape[2:], strides, dilations, opts.Padding())
        names = [x, self.add_initializer(weights, "w")]
        if len(inputs) > 2 and inputs[2] >= 0:
            names.append(self.add_initializer(self.constant(inputs[2]).astype(np.float32), "b"))
        raw = self.fresh("conv")
        self.node("Conv", names, [raw], kernel_shape=list(weights.shape[2:]), strides=strides,
                  dilations=dilations, pads=pads, group=group)
        self.activation(opts.FusedActivationFunction(), raw, out)

    def transpose_conv_bias(self, op):
        # MediaPipe's custom op: custom options are TfLiteTransposeConvParams
        # {padding, stride_width, stride_height}; weights [O, kh, kw, I], bias [O].
        inputs = op.InputsAsNumpy()
        raw_options = op.CustomOptionsAsNumpy().tobytes()
        padding, stride_w, stride_h = struct.unpack("<iii", raw_options[:12])
        weights = self.constant(inputs[1]).astype(np.float32)
        _, kh, kw, _ = weights.shape
        k_tflite_padding_same = 1  # TfLitePadding of the C API, not the schema's Padding
        if padding != k_tflite_padding_same or (kh, kw) != (stride_h, stride_w):
            raise ConversionError("Convolution2DTransposeBias: only SAME with kernel == stride")
        onnx_weights = weights.transpose(3, 0, 1, 2)  # [O,kh,kw,I] -> [I,O,kh,kw]
        bias = self.constant(inputs[2]).astype(np.float32)
        self.node("ConvTranspose",
                  [self.name(inputs[0]), self.add_initializer(onnx_weights, "wt"),
                   self.add_initializer(bias, "bt")],
                  [self.name(op.OutputsAsNumpy()[0])], kernel_shape=[kh, kw],
                  strides=[stride_h, stride_w])

    def elementwise(self, op, onnx_type, opts_cls):
        inputs = op.InputsAsNumpy()
        opts = options(op, opts_cls)
        names = [self.operand(inputs[0]), self.operand(inputs[1])]
        if not any(self.is_constant(i) for i in inputs):
            # A squeeze-excite gate [N,C,1,1] times a map [N,C,H,W]: OpenCV 4.6 turns that
            # into its Scale layer, which cannot take a batch; spread the gate to the map's
            # size so it is a plain elementwise product of equal shapes.
            shapes = [self.shape(i) for i in inputs]
            for small, large in ((0, 1), (1, 0)):
                if shapes[small][1:3] == [1, 1] and shapes[large][1:3] != [1, 1]:
                    _, height, width, _ = shapes[large]
                    roi = self.add_initializer(np.zeros(0, dtype=np.float32), "roi")
                    scales = self.add_initializer(
                        np.array([1, 1, height, width], dtype=np.float32), "scales")
                    spread = self.fresh("spread")
                    self.node("Resize", [names[small], roi, scales], [spread], mode="nearest")
                    names[small] = spread
        raw = self.fresh(onnx_type.lower())
        self.node(onnx_type, names, [raw])
        self.activation(opts.FusedActivationFunction(), raw, self.name(op.OutputsAsNumpy()[0]))

    def average_pool(self, op):
        inputs = op.InputsAsNumpy()
        out = self.name(op.OutputsAsNumpy()[0])
        opts = options(op, tflite.Pool2DOptions)
        _, height, width, _ = self.shape(inputs[0])
        if opts.FilterHeight() == height and opts.FilterWidth() == width:
            self.node("GlobalAveragePool", [self.name(inputs[0])], [out])
            return
        if opts.Padding() != tflite.Padding.VALID:
            raise ConversionError("AVERAGE_POOL_2D with SAME padding over part of the map")
        raw = self.fresh("pool")
        self.node("AveragePool", [self.name(inputs[0])], [raw],
                  kernel_shape=[opts.FilterHeight(), opts.FilterWidth()],
                  strides=[opts.StrideH(), opts.StrideW()])
        self.activation(opts.FusedActivationFunction(), raw, out)

    def mean(self, op):
        # MEAN over H and W with keep_dims (the landscape model's squeeze-excite blocks).
        inputs = op.InputsAsNumpy()
        axes = sorted(int(a) % 4 for a in np.asarray(self.constant(inputs[1])).reshape(-1))
        if axes != [1, 2] or not options(op, tflite.ReducerOptions).KeepDims():
            raise ConversionError("MEAN over axes %s: only H and W with keep_dims" % axes)
        self.node("GlobalAveragePool", [self.name(inputs[0])], [self.name(op.OutputsAsNumpy()[0])])

    def resize_bilinear(self, op):
        inputs = op.InputsAsNumpy()
        output = op.OutputsAsNumpy()[0]
        opts = options(op, tflite.ResizeBilinearOptions)
        if opts.AlignCorners():
            mode = "align_corners"
        elif opts.HalfPixelCenters():
            mode = "half_pixel"
        else:
            mode = "asymmetric"
        _, height, width, _ = self.shape(output)
        _, in_height, in_width, _ = self.shape(inputs[0])
        roi = self.add_initializer(np.zeros(0, dtype=np.float32), "roi")
        scales = self.add_initializer(
            np.array([1, 1, height / in_height, width / in_width], dtype=np.float32), "scales")
        self.node("Resize", [self.name(inputs[0]), roi, scales], [self.name(output)],
                  mode="linear", coordinate_transformation_mode=mode)

    def convert(self):
        graph_inputs = list(self.graph.InputsAsNumpy())
        graph_outputs = list(self.graph.OutputsAsNumpy())
        for j in range(self.graph.OperatorsLength()):
            op = self.graph.Operators(j)
            kind = op_name(self.model, op)
            inputs = op.InputsAsNumpy()
            outputs = op.OutputsAsNumpy()
            if kind == "DEQUANTIZE":
                self.constants[outputs[0]] = self.constant(inputs[0]).astype(np.float32)
            elif kind == "CONV_2D":
                self.conv(op, depthwise=False)
            elif kind == "DEPTHWISE_CONV_2D":
                self.conv(op, depthwise=True)
            elif kind == "RELU":
                self.node("Relu", [self.name(inputs[0])], [self.name(outputs[0])])
            elif kind == "LOGISTIC":
                self.node("Sigmoid", [self.name(inputs[0])], [self.name(outputs[0])])
            elif kind == "HARD_SWISH":
                # x * relu6(x + 3) / 6 == x * HardSigmoid(x; 1/6, 1/2); OpenCV 4.6 has no
                # Clip with min/max inputs, so HardSigmoid it is.
                gate = self.fresh("hardsigmoid")
                self.node("HardSigmoid", [self.name(inputs[0])], [gate], alpha=1.0 / 6, beta=0.5)
                self.node("Mul", [self.name(inputs[0]), gate], [self.name(outputs[0])])
            elif kind == "ADD":
                self.elementwise(op, "Add", tflite.AddOptions)
            elif kind == "MUL":
                self.elementwise(op, "Mul", tflite.MulOptions)
            elif kind == "AVERAGE_POOL_2D":
                self.average_pool(op)
            elif kind == "MEAN":
                self.mean(op)
            elif kind == "RESIZE_BILINEAR":
                self.resize_bilinear(op)
            elif kind == "CUSTOM:Convolution2DTransposeBias":
                self.transpose_conv_bias(op)
            else:
                raise ConversionError("operator %d: %s is not supported" % (j, kind))

        def value_info(index, name):
            n, h, w, c = self.shape(index)
            return helper.make_tensor_value_info(name, TensorProto.FLOAT, [n, c, h, w])

        if len(graph_inputs) != 1 or len(graph_outputs) != 1:
            raise ConversionError("expected one input and one output")
        self.nodes.insert(0, helper.make_node("Identity", ["input"], [self.name(graph_inputs[0])]))
        self.node("Identity", [self.name(graph_outputs[0])], ["output"])
        graph = helper.make_graph(self.nodes, "selfie_segmentation",
                                  [value_info(graph_inputs[0], "input")],
                                  [value_info(graph_outputs[0], "output")], self.initializers)
        model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                                  producer_name="lfslam tflite_to_onnx")
        model.ir_version = 7  # what OpenCV 4.6's bundled protobuf reader expects at most
        onnx.checker.check_model(model)
        return model


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("input", help="the .tflite file")
    parser.add_argument("output", help="the .onnx file to write")
    args = parser.parse_args()
    try:
        with open(args.input, "rb") as f:
            buf = f.read()
        model = Converter(buf).convert()
    except (OSError, ConversionError) as e:
        print("tflite_to_onnx: %s: %s" % (args.input, e), file=sys.stderr)
        return 2
    onnx.save(model, args.output)
    shape = [d.dim_value for d in model.graph.input[0].type.tensor_type.shape.dim]
    print("tflite_to_onnx: wrote %s (%d nodes, input %s)" % (args.output, len(model.graph.node), shape))
    return 0


if __name__ == "__main__":
    sys.exit(main())
