"""The networks of UniGrasp (DESIGN.md section 7): gripper autoencoder, object encoder, PSSN.

Plain torch ops only, so that every model exports to ONNX (opset >= 17) without custom operators.
Tensors are channel-last, ``(B, ..., C)``: a 1x1 convolution over points is then a ``Linear`` on the
last axis (the same weights and the same arithmetic), and normalisation is a per-point LayerNorm.
"""
