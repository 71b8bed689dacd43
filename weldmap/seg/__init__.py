"""The weld segmenter: the SegFormer model, its data, training, its ONNX twin and the inference options."""
