# @package _global_
# Table II: no Stage-1 instruction tuning (Stage 2 starts from the untuned VLM).
ablation_name: no_stage1
stages: [stage2]
