"""Accuracy against the path-traced truth, timing, the render loops, and the tables and figures built from them."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "metrics": ["ACCURACY_METRICS", "TABLE_METRICS", "Lpips"],
    "evaluate": ["evaluate_points", "evaluate_heldout", "heldout_scores"],
    "timing": ["display_twin", "time_method", "time_methods", "timing_rows", "timing_twin"],
    "render_loop": ["measure"],
    "compression": ["evaluate_compression"],
    "tables": ["LAYOUTS", "SCENE_LAYOUTS", "write_table", "write_layout_table"],
    "study": ["score_study_model", "study_table"],
    "paper": ["paper_tables", "paper_comparison", "paper_comparison_summary", "write_paper_comparison"],
})
