"""Stage 0: the tiny foundation the tiny preset adapts, pretrained on the embedded world (docs/foundation.md).

What DINOv2 learnt from the web, the tiny image encoder learns here from procedural renders the simulator labels
for free, on scenes of their own (never the benchmark's): :mod:`.labels` (the dense labels), :mod:`.render_set`
(the rendered set, cached), :mod:`.image_encoder` (its pretraining objective and the linear probe that measures it).
"""
