"""What an engine loads: ONNX models with their metadata, int8 quantisation, GGX-prefiltered and cube maps."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "export": ["ExportError", "export_onnx", "export_checked"],
    "quantize": ["quantize_checked"],
    "prefilter": ["prefilter_ggx", "write_engine_maps", "read_prefiltered_exr"],
})
