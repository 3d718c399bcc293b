# Scenario overlay (tf_core.overlay): controller weights for any scenario.
format: tf-overlay/1
description: 'tf-tune: the law''s weights found by search, one set per scenario class
  as the paper has (Eq. 52 class: nominal, cases 1-2 and the model error; wind class:
  wind0, wind600)'
controller:
  delta: 0.0075
  q_h: 7363.796664410581
  q_v: 1.0
  q_gamma: 1.0
  r_eta: 0.001
  r_alpha: 0.2
scenarios:
  wind0:
    delta: 0.007485248733658733
    q_h: 2844.7864323066997
    q_v: 2.4137354227293146
    q_gamma: 0.7066110707386849
    r_eta: 0.0003675487903509468
    r_alpha: 0.6293236202757249
  wind600:
    delta: 0.007485248733658733
    q_h: 2844.7864323066997
    q_v: 2.4137354227293146
    q_gamma: 0.7066110707386849
    r_eta: 0.0003675487903509468
    r_alpha: 0.6293236202757249
tuning:
  controller:
    study: tf-tune
    trial: 1
    trials: 18
    score: 511010.30910318997
    contacts: 0
    worst_undershoot_ft: 107.13810347743362
    mean_settling_ft: 29649.875544663733
  wind:
    study: tf-tune (--scenario wind0 wind600 --dispersed 0)
    trial: 21
    trials: 25
    contacts: 0
    worst_undershoot_ft: 38.773158446566164
    terminal_violations: 46.402666858341675
    mean_settling_ft: 9262.182270781661
  model_error: 'study tf-tune (--scenario model_error --dispersed 0), 47 trials: none
    beat the controller: set (its trial 1)'
