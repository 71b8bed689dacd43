"""The segmenter through ONNX Runtime: its ONNX twin, exported from a checkpoint, and the session
that runs it on the CPU.

On 2 AVX2 cores a SegFormer-B0 forward at 960x544 takes 0.42 s in ONNX Runtime against 0.60 s
in torch (benchmarks/segment_bench.py), at the same logits to 1e-5. The twin lies
beside its checkpoint (``NAME.onnx`` next to ``NAME.safetensors``) and records the checkpoint's
SHA-256, so that a twin left over from other weights is never used. It is exported through
torch.export (``torch.onnx.export(dynamo=True)``) with the image's height and width dynamic:
the TorchScript exporter gets SegFormer's attention wrong (logits off by up to 10).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import torch

from weldmap.errors import InputFileError
from weldmap.seg.model import load_checkpoint

WEIGHTS_HASH_KEY = "weights_sha256"
"""The ONNX metadata entry that names the checkpoint a twin was exported from."""
MAX_PROBABILITY_DIFFERENCE = 1e-3
"""An export is kept only when its weld probability matches torch's this closely."""
EXPORT_SHAPE_HW = (544, 960)
"""The example input the export traces; height and width are dynamic (multiples of 32 from 32 up)."""


def weights_sha256(weights: Path) -> str:
    return hashlib.sha256(Path(weights).read_bytes()).hexdigest()


def twin_of(weights: Path) -> Path:
    return Path(weights).with_suffix(".onnx")


class _Logits(torch.nn.Module):
    def __init__(self, model: torch.nn.Module):
        super().__init__()
        self.model = model

    def forward(self, pixel_values: torch.Tensor) -> torch.Tensor:
        return self.model(pixel_values=pixel_values).logits


def export_onnx(weights: Path, out: Path | None = None) -> Path:
    """Write the checkpoint's ONNX twin (default: beside it) and check it against torch on a
    random image; returns its path. The file appears only once it has passed."""
    import onnx

    out = Path(out) if out is not None else twin_of(weights)
    model = _Logits(load_checkpoint(weights)).eval()  # the wrapper too: export reads its mode
    example = torch.rand(1, 3, *EXPORT_SHAPE_HW, generator=torch.Generator().manual_seed(0))
    side = {2: torch.export.Dim("height", min=32, max=4096), 3: torch.export.Dim("width", min=32, max=4096)}
    program = torch.onnx.export(model, (example,), input_names=["pixel_values"], output_names=["logits"],
                                dynamo=True, dynamic_shapes={"pixel_values": side}, verbose=False)
    partial = out.with_name(f".{out.name}.partial")
    program.save(str(partial))
    graph = onnx.load(str(partial))
    graph.metadata_props.add(key=WEIGHTS_HASH_KEY, value=weights_sha256(weights))
    onnx.save(graph, str(partial))
    with torch.no_grad():
        expected = torch.softmax(model(example), dim=1).numpy()
    got = torch.softmax(torch.from_numpy(OnnxSegmenter(partial).logits(example.numpy())), dim=1).numpy()
    worst = float(np.abs(got - expected).max())
    if worst > MAX_PROBABILITY_DIFFERENCE:
        partial.unlink()
        raise RuntimeError(f"the ONNX export of {weights} gives probabilities {worst:.2e} off torch's (at most "
                           f"{MAX_PROBABILITY_DIFFERENCE:g}); segment with --backend torch")
    partial.replace(out)
    return out


class OnnxSegmenter:
    """An ONNX twin in an ONNX Runtime session on the CPU, one thread per core this process may use."""

    def __init__(self, path: Path, weights: Path | None = None):
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = len(os.sched_getaffinity(0))
        options.log_severity_level = 3  # warnings about unused initializers are no news
        try:
            self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime raises its own exception types for unreadable files
            raise InputFileError(f"{path} is not a readable ONNX model ({err}); export it again with "
                                 "`weldmap export-onnx WEIGHTS`") from err
        if weights is not None:
            recorded = self.session.get_modelmeta().custom_metadata_map.get(WEIGHTS_HASH_KEY)
            if recorded != weights_sha256(weights):
                raise InputFileError(f"{path} was exported from other weights than {weights}: export it again "
                                     f"with `weldmap export-onnx {weights}`, or segment with --backend torch")

    def logits(self, pixel_values: np.ndarray) -> np.ndarray:
        """Logits (1, 2, H/4, W/4) float32 of pixel_values (1, 3, H, W) float32, normalized as to_tensor does."""
        return self.session.run(["logits"], {"pixel_values": np.ascontiguousarray(pixel_values, np.float32)})[0]


def twin_session(weights: Path) -> OnnxSegmenter | None:
    """The checkpoint's ONNX twin in a session when it exists and was exported from these
    weights, else None (torch runs the checkpoint instead)."""
    path = twin_of(weights)
    if not path.is_file():
        return None
    try:
        return OnnxSegmenter(path, weights)
    except InputFileError:
        return None
