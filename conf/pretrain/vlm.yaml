# The tiny VLM, InternVL2's stand-in: the InternVL architecture of vlm=tiny with a finer vision tower (7-pixel
# patches, pixel shuffle 0.25, so the language model still sees 16 tokens per view), every weight trained on
# grounded questions about renders of scenes of their own (split "pretrain", never the benchmark's): naming,
# pointing, where an object lies, counting, which is nearer (beacon.foundation.grounded_qa). Exported as a
# transformers -hf InternVL folder, loaded by model/vlm=internvl_hf.
name: vlm
kind: vlm
vlm:
  image_size: ${data.image_size}
  patch_size: 7
  downsample_ratio: 0.25
  vision_width: 128
  vision_layers: 3
  text_width: 256
  text_layers: 3
  heads: 4
# Continued pretraining: start from the weights of a shipped tiny VLM (a zoo name, e.g. tiny-vlm) or of a run's vlm/
# folder, of the architecture above; null starts from random weights.
init_from: null
# Weight of the vision tower's dense objective beside the answers' loss: linear heads on its patches read the category
# and colour of the furniture piece each patch shows (0 turns it off; beacon.foundation.vlm.VLMPretraining).
dense_weight: 1.0
# The weight of the patches that show no furniture (about 92% of them) in that objective, furniture patches weighing 1.
dense_none_weight: 1.0
# Weight of the grounding loss: where a question names one piece, the first attention head of the language model's
# last layer learns to look at that piece's image tokens (beacon.foundation.vlm.VLMPretraining.grounding_loss; 0
# turns it off).
grounding_weight: 0.0
train_set:           # 800 scenes × 6 poses = 4 800 observations, 8 questions each
  split: pretrain
  scenes: 800
  poses_per_scene: 6
  seed: ${seed}
  image_size: ${data.image_size}
turns: 8
# The share of conversations that open with a caption of every view ("describe the views"); the others start with a
# question, as every prompt after pretraining does.
caption_share: 0.5
optim:
  lr: 1.0e-3
  weight_decay: 0.01
  warmup_steps: 100
  max_steps: 1200
  batch_size: 16
# Every N steps, exact match by kind on the test set's questions (the learning curve in metrics.json).
curve_every_n_steps: 400
test_set:            # the benchmark's val houses
  split: val
  scenes: ${data.val_scenes}
  poses_per_scene: 5
  seed: ${data.seed}
  image_size: ${data.image_size}
test_turns: 6
