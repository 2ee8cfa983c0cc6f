"""beacon — language-conditioned navigation affordance prediction under occlusion (BEACON)."""

__version__ = "0.1.0"


def __getattr__(name: str):
    """``from beacon import Predictor`` without importing torch for ``import beacon``."""
    if name in ("Predictor", "Affordance"):
        from beacon import predictor

        return getattr(predictor, name)
    raise AttributeError(f"module 'beacon' has no attribute {name!r}")
