"""The learned half of the method (paper Sec. III-D, IV-A): the grasp reward network psi.

- :mod:`binpick.model.network`   the fully convolutional network and its named architectures (torch)
- :mod:`binpick.model.inputs`    orthographic images -> network input channels (NumPy only)
- :mod:`binpick.model.selection` the selection functions sigma (NumPy only)

This package never imports mujoco.  Modules that need torch import it themselves, so that a
deployment with ONNX Runtime needs no torch.
"""
