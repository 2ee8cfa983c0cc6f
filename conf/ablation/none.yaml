# @package _global_
# The full model: changes nothing. Every other file in this folder changes exactly one thing.
ablation_name: none
