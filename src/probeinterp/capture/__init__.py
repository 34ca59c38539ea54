"""HDR panoramas rendered with Mitsuba 3 at a scene's capture positions, and what each capture job renders."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "render": ["PanoramaRenderer", "capture", "captured_positions", "read_dropped"],
    "settings": ["capture_params", "capture_settings"],
})
