"""Sample schema, construction pipeline, store, DataModule and Stage-1 answers."""

from beacon.data.store import DatasetError, SplitDataset, open_split

__all__ = ["DatasetError", "SplitDataset", "open_split"]
