"""Shared by every layer: atomic files, HDR panoramas (EXR), training encodings, method names, devices."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "atomic": ["atomic_path", "write_text"],
    "logs": ["logged"],
    "panorama": ["PanoramaError", "read_exr", "write_exr", "read_geometry", "to_ldr", "signed_error", "pixel_directions",
                  "direction_to_pixel"],
    "encoding": ["encode", "decode", "to_unit"],
    "names": ["MODELS", "CNN_METHODS", "PROBE_METHODS", "REPROJECT", "METHODS", "DEPTH_AWARE", "NOISE_FLOOR"],
    "device": ["DeviceError", "select_device", "device_name", "has_bf16_units"],
})
