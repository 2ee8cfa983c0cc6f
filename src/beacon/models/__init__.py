"""Registered model components (vlm/, bev/, fusion/, heads/, losses/) and the composed BEACON model."""

from beacon.models import kinds  # noqa: F401  (defines the component kinds before any component registers)
