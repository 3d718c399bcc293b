# Scenario overlay (tf_core.overlay): controller weights for any scenario.
format: tf-overlay/1
description: 'tf-tune: the law''s weights found by search, one set per scenario class
  as the paper has (Eq. 52 class: nominal, cases 1-2; model error, with the model-error
  estimate; wind class: wind0, wind600)'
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
  model_error:
    delta: 0.0024889469079135422
    q_h: 14240.940509957856
    q_v: 19.680582586698026
    q_gamma: 1.136550539444016
    r_eta: 0.0007916872251199788
    r_alpha: 0.042128730174360564
    bias_time_constant_s: 0.1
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
  model_error:
    study: tf-tune (--scenario model_error --dispersed 0 --bias-time-constant 0.1
      --seed 31)
    trial: 185
    trials: 200
    contacts: 0
    worst_undershoot_ft: 0.43673024161802554
    mean_settling_ft: 6766.803696553033
    terminal_violations: 0.0
    note: the law with the model-error estimate (tf_core.model_error_aware, not in
      the paper); without it 403 trials found no set within 50 ft whose terminal errors
      were no worse than the paper gains'
