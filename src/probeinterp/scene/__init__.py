"""Configs and scene files (validated against the schemas shipped here), the probes' triangulation, the ROI's
coordinate normalisation and the Mitsuba scene a scene file describes."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "config": ["ConfigError", "Scene", "read_yaml", "load_config", "validate_config", "scene_config", "load_scene"],
    "triangulation": ["Triangulation", "TriangulationError", "coverage"],
    "normalisation": ["Normalisation"],
    "scenegen": ["load_mitsuba_scene"],
    "backend": ["BackendError", "mitsuba"],
})
