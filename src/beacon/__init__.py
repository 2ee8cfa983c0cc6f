"""beacon — language-conditioned navigation affordance prediction under occlusion (BEACON)."""

__version__ = "0.1.0"
