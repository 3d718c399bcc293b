# Scenario overlay (tf_core.overlay): controller weights for any scenario.
format: tf-overlay/1
description: 'tf-tune: the law''s weights found by search (one set for every scenario)'
controller:
  delta: 0.0075
  q_h: 7363.796664410581
  q_v: 1.0
  q_gamma: 1.0
  r_eta: 0.001
  r_alpha: 0.2
tuning:
  study: tf-tune
  trial: 1
  trials: 18
  score: 511010.30910318997
  contacts: 0
  worst_undershoot_ft: 107.13810347743362
  mean_settling_ft: 29649.875544663733
