# Stage 1: language modelling on the templated answer tokens.
_target_: beacon.models.loss.lm.LanguageModellingLoss
