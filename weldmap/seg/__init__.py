"""The weld segmenter: the SegFormer model, its data, training, its ONNX twin and the inference options."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "options": ["Inference", "SegmentOptions", "TWO_SCALES"],
    "model": ["build_model", "load_checkpoint", "predict_probability", "save_checkpoint"],
    "onnx_twin": ["OnnxSegmenter", "export_onnx"],
    "train": ["TrainConfig"],
})
