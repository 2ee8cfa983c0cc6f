"""The Ego-Aligned VLM: InternVL (transformers' native classes) with a [NAV] token and a 3D position encoding."""
