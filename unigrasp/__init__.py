"""UniGrasp: grasps for any hand from its URDF or MJCF, IK-verified, on a CPU.

Layers (DESIGN.md section 2): ``unigrasp.hands`` (hand model), ``unigrasp.clouds`` (point clouds),
``unigrasp.grasp`` (force closure, IK, the validity oracle), ``unigrasp.inference`` (ONNX).
This package never imports torch or fastapi.
"""

__version__ = "0.1.0"
