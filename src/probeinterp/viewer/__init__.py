"""The interactive comparison viewer (results/viewer/index.html): every scene's maps, error maps, metrics,
triangulation and render loop as static files a browser opens from disk, with no network. Above evaluation:
it only presents what the evaluation wrote."""
import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "rgbe": ["encode_rgbe", "decode_rgbe", "rgbe_png"],
    "assets": ["ViewerError", "SceneSources", "scene_manifest", "build_scene_assets"],
    "page": ["build_page"],
})
