"""The CNNs' datasets, training (resumable, checked), channel pruning and training benchmarks."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "dataset": ["pack", "pack_reprojected", "TrainingSet"],
    "training": ["TrainingError", "train"],
    "pruning": ["pruned_initial", "pruned_state"],
    "planes": ["plane_heights", "split_planes"],
})
