"""Build-time reader of a ``.tflite`` flatbuffer into plain numpy (adapter over the ``tflite`` package).

Only what the BlazePose import needs: every operator (kind, input/output tensor ids, the options that
change the arithmetic), tensor names and shapes, constant data (float16 weights read through their
``DEQUANTIZE`` op as float32), and which operators feed a given output. Never used at run time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pose2robot.errors import Pose2RobotError

_NUMPY_OF_TFLITE_TYPE = {0: np.float32, 1: np.float16, 2: np.int32, 3: np.uint8, 4: np.int64, 9: np.int8}
_PADDING = {0: "same", 1: "valid"}


@dataclass(frozen=True)
class TfliteOp:
    """One operator: ``index`` in the graph, ``kind`` (e.g. ``"CONV_2D"``), tensor ids, parsed ``options``."""

    index: int
    kind: str
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TfliteGraph:
    """Subgraph 0 of a model: ``ops`` in execution (topological) order, tensor ``names`` and ``shapes``,
    ``inputs`` / ``outputs`` tensor ids, and the raw ``constants`` (tensor id -> array)."""

    ops: tuple[TfliteOp, ...]
    names: tuple[str, ...]
    shapes: tuple[tuple[int, ...], ...]
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    constants: dict[int, np.ndarray]

    def producer(self) -> dict[int, TfliteOp]:
        return {t: op for op in self.ops for t in op.outputs}

    def output_id(self, name: str) -> int:
        for t in self.outputs:
            if self.names[t] == name:
                return t
        raise Pose2RobotError(f"the graph has no output {name!r}; outputs: {[self.names[t] for t in self.outputs]}")

    def constant(self, tensor: int) -> np.ndarray:
        """A constant tensor as float32, through the DEQUANTIZE (float16 storage) and DENSIFY (sparse
        storage, densified when read) ops that produce it."""
        prod = self.producer()
        t = tensor
        while t not in self.constants:
            op = prod.get(t)
            if op is None or op.kind not in ("DEQUANTIZE", "DENSIFY"):
                break
            t = op.inputs[0]
        if t in self.constants:
            return self.constants[t].astype(np.float32)
        raise Pose2RobotError(f"tensor {tensor} ({self.names[tensor]}) is not a constant")

    def ancestors(self, output_names: list[str]) -> list[TfliteOp]:
        """The operators (excluding DEQUANTIZE and DENSIFY) that the named outputs depend on, in graph order."""
        prod = self.producer()
        seen: set[int] = set()
        stack = [self.output_id(n) for n in output_names]
        while stack:
            op = prod.get(stack.pop())
            if op is None or op.index in seen:
                continue
            seen.add(op.index)
            stack.extend(op.inputs)
        return [op for op in self.ops if op.index in seen and op.kind not in ("DEQUANTIZE", "DENSIFY")]


def _options(model: Any, op: Any, kind: str) -> dict[str, Any]:
    import tflite

    table = op.BuiltinOptions()
    classes = {
        "CONV_2D": tflite.Conv2DOptions,
        "DEPTHWISE_CONV_2D": tflite.DepthwiseConv2DOptions,
        "ADD": tflite.AddOptions,
        "RESIZE_BILINEAR": tflite.ResizeBilinearOptions,
        "MAX_POOL_2D": tflite.Pool2DOptions,
    }
    if kind not in classes or table is None:
        return {}
    o = classes[kind]()
    o.Init(table.Bytes, table.Pos)
    if kind == "ADD":
        return {"act": o.FusedActivationFunction()}
    if kind == "RESIZE_BILINEAR":
        return {"align_corners": bool(o.AlignCorners()), "half_pixel_centers": bool(o.HalfPixelCenters())}
    if kind == "MAX_POOL_2D":
        return {"filter": (o.FilterHeight(), o.FilterWidth()), "stride": (o.StrideH(), o.StrideW()),
                "padding": _PADDING[o.Padding()], "act": o.FusedActivationFunction()}  # fmt: skip
    out = {"stride": (o.StrideH(), o.StrideW()), "padding": _PADDING[o.Padding()],
           "act": o.FusedActivationFunction(), "dilation": (o.DilationHFactor(), o.DilationWFactor())}  # fmt: skip
    if kind == "DEPTHWISE_CONV_2D":
        out["multiplier"] = o.DepthMultiplier()
    return out


def _index_vector(table: Any, kind: int) -> np.ndarray:
    import tflite

    vector = {1: tflite.Int32Vector, 2: tflite.Uint16Vector, 3: tflite.Uint8Vector}[kind]()
    vector.Init(table.Bytes, table.Pos)
    return np.asarray(vector.ValuesAsNumpy(), dtype=np.int64)


def densify_csr(values: np.ndarray, shape: tuple[int, ...], segments: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """The dense tensor of a TFLite sparse constant whose leading dimensions are dense and whose last one is
    CSR (what the pose detector stores; the ``DENSIFY`` op's arithmetic): row ``r`` of the flattened leading
    dimensions holds ``values[segments[r]:segments[r + 1]]`` at the columns ``indices[...]``."""
    rows, cols = int(np.prod(shape[:-1])), shape[-1]
    if segments.shape != (rows + 1,) or segments[0] != 0 or segments[-1] != values.size or values.size != indices.size:
        raise Pose2RobotError(f"inconsistent CSR sparsity: {rows} rows, {segments.size} segments, "
                              f"{indices.size} indices, {values.size} values")  # fmt: skip
    if indices.size and (indices.min() < 0 or indices.max() >= cols or np.any(np.diff(segments) < 0)):
        raise Pose2RobotError(f"CSR indices outside [0, {cols}) or decreasing segments")
    dense = np.zeros((rows, cols), values.dtype)
    dense[np.repeat(np.arange(rows), np.diff(segments)), indices] = values
    return dense.reshape(shape)


def _densify(values: np.ndarray, shape: tuple[int, ...], sparsity: Any, name: str) -> np.ndarray:
    order = [int(i) for i in sparsity.TraversalOrderAsNumpy()]
    meta = [sparsity.DimMetadata(i) for i in range(sparsity.DimMetadataLength())]
    supported = (order == list(range(len(shape))) and sparsity.BlockMapLength() == 0 and len(meta) == len(shape)
                 and all(m.Format() == 0 for m in meta[:-1]) and meta[-1].Format() == 1)  # fmt: skip
    if not supported:
        raise Pose2RobotError(f"sparse tensor {name}: only dense leading dimensions + a CSR last one are read")
    last = meta[-1]
    segments = _index_vector(last.ArraySegments(), last.ArraySegmentsType())
    indices = _index_vector(last.ArrayIndices(), last.ArrayIndicesType())
    return densify_csr(values, shape, segments, indices)


def read_tflite(path: Path | str) -> TfliteGraph:
    """Parse ``path`` (Pose2RobotError when it is missing, unreadable or the ``tflite`` package is absent)."""
    try:
        import tflite
    except ImportError:
        raise Pose2RobotError(
            "reading a .tflite needs the import extra: pip install 'pose2robot[import]' (tflite)"
        ) from None
    path = Path(path)
    try:
        buf = path.read_bytes()
        model = tflite.Model.GetRootAsModel(buf, 0)
        graph = model.Subgraphs(0)
    except (OSError, ValueError, IndexError) as exc:
        raise Pose2RobotError(f"cannot read the TFLite model {path}: {exc}") from None
    kinds = {v: k for k, v in vars(tflite.BuiltinOperator).items() if not k.startswith("_")}
    ops = []
    for i in range(graph.OperatorsLength()):
        op = graph.Operators(i)
        code = model.OperatorCodes(op.OpcodeIndex())
        kind = kinds[max(code.BuiltinCode(), code.DeprecatedBuiltinCode())]
        ops.append(TfliteOp(i, kind, tuple(int(t) for t in op.InputsAsNumpy()),
                            tuple(int(t) for t in op.OutputsAsNumpy()), _options(model, op, kind)))  # fmt: skip
    names, shapes, constants = [], [], {}
    for t in range(graph.TensorsLength()):
        tensor = graph.Tensors(t)
        names.append(tensor.Name().decode())
        shape = tuple(int(d) for d in tensor.ShapeAsNumpy()) if tensor.ShapeLength() else ()
        shapes.append(shape)
        data = model.Buffers(tensor.Buffer()).DataAsNumpy() if tensor.Buffer() else 0
        if not isinstance(data, int) and tensor.Type() in _NUMPY_OF_TFLITE_TYPE:
            values = np.frombuffer(data.tobytes(), _NUMPY_OF_TFLITE_TYPE[tensor.Type()])
            sparsity = tensor.Sparsity()
            constants[t] = values.reshape(shape) if sparsity is None else _densify(values, shape, sparsity, names[-1])
    return TfliteGraph(tuple(ops), tuple(names), tuple(shapes), tuple(int(t) for t in graph.InputsAsNumpy()),
                       tuple(int(t) for t in graph.OutputsAsNumpy()), constants)  # fmt: skip
