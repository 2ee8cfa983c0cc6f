# An external model's predictions, one JSONL line per sample (beacon.baselines.scoring; docs/baselines.md).
name: jsonl
path: null   # the JSONL file (required)
