"""The BEACON model: one folder per component kind, named as its config group ``conf/model/<kind>/`` (vlm/, pos3d/,
image_branch/, geometry_branch/, gate/, fusion/, head/, loss/; one component per file, named as its config option),
the interfaces (kinds.py), the BEV encoder that composes the branches and the gate (bev_encoder.py) and the builder
(composed.py)."""

from beacon.models import kinds  # noqa: F401  (defines the component kinds before any component registers)
