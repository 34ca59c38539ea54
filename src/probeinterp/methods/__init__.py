"""Every way of getting an environment map at a point, behind one protocol (methods.protocol.Method): the
probe blends, the CNNs, the depth-aware reprojection, ONNX Runtime, a stack of planes, the noise floor's repeat
render and the real-time probe; the model registry says what differs between the CNNs."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "protocol": ["Method", "HdrMethod"],
    "probes": ["ProbeBlend"],
    "cnn": ["CNNMethod"],
    "reproject": ["Reprojection", "ProbeGeometry"],
    "onnx": ["OnnxRuntimeMethod", "onnx_session"],
    "repeat": ["RepeatRender"],
    "stack": ["PlaneStack"],
    "realtime": ["RealtimeProbe"],
    "inference": ["optimise_for_inference"],
    "registry": ["MODEL_REGISTRY", "build_model"],
    "loader": ["load_methods"],
})
