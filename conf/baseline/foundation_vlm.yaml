# The pretrained tiny VLM as a zero-shot image-space pointing model (beacon.foundation.pointer; docs/baselines.md):
# asked "point to {instruction}", scored by the image-space protocol. path: a shipped name or a local -hf folder.
name: foundation_vlm
path: tiny-vlm
mode: all_views   # or oracle_view: only the view that contains the target direction (the others black)
